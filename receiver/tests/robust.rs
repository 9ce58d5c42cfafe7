//! Property tests: whatever the network delivers, the receiver orders it correctly
//! and never panics or produces a non-finite vertex.

use std::sync::OnceLock;
use std::time::{Duration, Instant};

use facecast_protocol::codec::crc16;
use facecast_protocol::{Calibration, FrameParams, NUM_POINTS, Pose, encode};
use facecast_receiver::conceal::{ConcealConfig, Orderer};
use facecast_receiver::{Avatar, Pipeline};
use proptest::prelude::*;

fn packet(seq: u64, calib: &Calibration) -> [u8; 64] {
    let mut p = FrameParams::no_face(seq, seq * 33_333, calib.epoch);
    p.face = true;
    p.pose = Pose {
        roll_deg: 2.0,
        pitch_deg: -3.0,
        yaw_deg: 5.0,
    };
    p.translation = [320.0, 240.0];
    p.scale = 1.7;
    p.points = calib.project(p.pose, p.translation, p.scale);
    p.valid = [true; NUM_POINTS];
    p.eye_open = [1.0; 2];
    encode(&p, calib)
}

fn avatar() -> Avatar {
    static A: OnceLock<Avatar> = OnceLock::new();
    A.get_or_init(|| facecast_receiver::builtin::builtin("female").unwrap())
        .clone()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn any_arrival_order_is_delivered_increasing_and_fully_accounted(
        arrivals in proptest::collection::vec(0u64..60, 1..150)
    ) {
        let calib = Calibration::generic();
        let mut o = Orderer::new();
        for &s in &arrivals {
            o.push_datagram(&packet(s, &calib));
        }
        let delivered: Vec<u64> = std::iter::from_fn(|| o.poll_frame()).map(|d| d.params.sequence).collect();
        prop_assert!(delivered.windows(2).all(|w| w[0] < w[1]), "{delivered:?}");
        let st = o.stats();
        let (first, last) = (delivered[0], *delivered.last().unwrap());
        prop_assert_eq!(st.delivered + st.lost + st.late, last - first + 1, "{:?}", st);
        prop_assert_eq!(st.delivered + st.late + st.duplicates, arrivals.len() as u64, "{:?}", st);
        prop_assert_eq!(st.delivered as usize, delivered.len());
    }

    #[test]
    fn garbage_datagrams_and_calibrations_never_panic_or_go_non_finite(
        datagrams in proptest::collection::vec(
            (proptest::collection::vec(any::<u8>(), 0..80), any::<bool>(), any::<bool>()), 1..40),
        layout in proptest::array::uniform22(proptest::array::uniform3(-500.0f32..500.0)),
    ) {
        let mut pipe = Pipeline::new(avatar(), ConcealConfig::default());
        let t0 = Instant::now();
        let _ = pipe.push_calibration(Calibration::new(3, layout), t0);
        for (k, (mut bytes, fix_crc, version)) in datagrams.into_iter().enumerate() {
            if bytes.len() >= 64 {
                bytes.truncate(64);
                if version {
                    bytes[0] = (bytes[0] & 0x0F) | 0x10;
                    bytes[1] = 3;
                }
                if fix_crc {
                    let crc = crc16(&bytes[..62]);
                    bytes[62..].copy_from_slice(&crc.to_be_bytes());
                }
            }
            let now = t0 + Duration::from_millis(33 * k as u64);
            pipe.push_datagram(&bytes, now);
            let f = pipe.frame_at(now);
            prop_assert!(f.posed.iter().chain(f.front).all(|v| v.is_finite()));
        }
        let f = pipe.frame_at(t0 + Duration::from_secs(10));
        prop_assert!(f.front.iter().all(|v| v.is_finite()));
    }
}

//! `facecast-sender track` as a library call: records, and packets that decode on their
//! own with the calibrations issued.

use facecast_protocol::codec::Reference;
use facecast_protocol::record::read_records;
use facecast_protocol::{Calibration, PACKET_LEN, decode};
use facecast_sender::source::sim::SimSource;
use facecast_sender::track::track;
use facecast_track::{Tracker, TrackerConfig};

#[test]
fn tracking_a_sim_source_writes_records_and_decodable_packets() {
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/../sim/scripts/neutral.toml");
    let mut src = SimSource::open(Some(std::path::Path::new(script)), None).unwrap();
    let mut tracker = Tracker::new(TrackerConfig::default());
    let mut records = Vec::new();
    let mut packets = Vec::new();
    let summary = track(
        &mut src,
        &mut tracker,
        Some(30),
        &mut records,
        Some(&mut packets),
        |_| {},
    )
    .unwrap();
    assert_eq!(summary.frames, 30);
    assert_eq!(summary.with_face, 30);
    assert_eq!(
        summary.calibrations.len(),
        1,
        "one calibration in the first frames"
    );
    let recs = read_records(&records[..]).unwrap();
    assert_eq!(recs.len(), 30);
    assert_eq!(packets.len(), 30 * PACKET_LEN);
    let calib = &summary.calibrations[0];
    let mut reference = Reference {
        sequence: 0,
        capture_time_us: 0,
    };
    for (k, chunk) in packets.chunks(PACKET_LEN).enumerate() {
        let c = if facecast_protocol::codec::peek(chunk).unwrap().epoch == calib.epoch {
            calib.clone()
        } else {
            Calibration::generic()
        };
        let p = decode(chunk, &c, reference).unwrap();
        assert_eq!(p.sequence, k as u64);
        let r = recs[k].points.unwrap();
        // The packet quantises; points stay within a pixel of the record.
        for i in 0..22 {
            let d = ((p.points[i][0] - r[i][0]).powi(2) + (p.points[i][1] - r[i][1]).powi(2)).sqrt();
            assert!(d < 1.0, "frame {k} point {i}: {d}");
        }
        reference = Reference::of(&p);
    }
}

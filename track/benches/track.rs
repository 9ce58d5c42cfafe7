//! Tracking speed at 640×480 on one core: a tracking frame (pupils, 20 jet points,
//! pose, gaze) and, separately, the first acquisition (pupil search over the whole
//! frame and the bunch detection), and the kernel bank rebuilt for a turned head's
//! pose, alone and for every surface turn of the 20 points. Frames are drawn test patterns, so the bench needs
//! no simulator.

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use facecast_track::gabor::Bank;
use facecast_track::pattern::{Pattern, render};
use facecast_track::surface::{self, PointBanks};
use facecast_track::{ModelJets, Tracker, TrackerConfig};
use glam::Vec2;

fn model() -> ModelJets {
    let faces = [
        Pattern::frontal(300.0, 220.0, 100.0),
        Pattern::frontal(340.0, 230.0, 118.0),
    ];
    let frames: Vec<_> = faces
        .iter()
        .enumerate()
        .map(|(k, f)| render(f, k as u64))
        .collect();
    ModelJets::learn(
        frames
            .iter()
            .zip(&faces)
            .map(|(fr, f)| (fr, f.points.map(|p| p.to_array()), None)),
    )
    .unwrap()
}

fn bench(c: &mut Criterion) {
    let cfg = TrackerConfig {
        model: Some(model()),
        ..TrackerConfig::default()
    };
    let face = Pattern::frontal(320.0, 210.0, 110.0);
    // A calibrated tracker, then a loop of frames of a face moving back and forth.
    let frames: Vec<_> = (0..16u64)
        .map(|k| {
            let dx = if k < 8 { k as f32 } else { 16.0 - k as f32 };
            let mut f = render(&face.clone().shifted(Vec2::new(2.0 * dx, 0.5 * dx)), k);
            f.capture_time_us = k * 33_333;
            f
        })
        .collect();
    let mut tracker = Tracker::new(cfg.clone());
    for k in 0..8u64 {
        let mut f = render(&face, 100 + k);
        f.capture_time_us = k * 33_333;
        tracker.track(&f).unwrap();
    }
    assert!(
        tracker.calibration().is_some(),
        "the bench tracks a calibrated face"
    );
    let mut g = c.benchmark_group("track_640x480");
    g.throughput(Throughput::Elements(1));
    let mut k = 0usize;
    let mut t = 8u64;
    g.bench_function("tracking_frame", |b| {
        b.iter(|| {
            let mut f = frames[k % frames.len()].clone();
            t += 1;
            f.capture_time_us = t * 33_333;
            k += 1;
            let out = tracker.track(&f).unwrap();
            assert!(out.params.face);
            out
        })
    });
    g.bench_function("first_acquisition", |b| {
        b.iter_batched(
            || (Tracker::new(cfg.clone()), frames[0].clone()),
            |(mut tr, f)| tr.track(&f).unwrap(),
            BatchSize::LargeInput,
        )
    });
    // A head turning: the kernels are rebuilt for its pose on each frame its
    // orientation has moved by more than `Bank::suits_posed` allows.
    let r = facecast_protocol::pose::rotation(facecast_protocol::Pose {
        roll_deg: 8.0,
        pitch_deg: -5.0,
        yaw_deg: 20.0,
    });
    let shape = facecast_track::surface::shape(r, 0);
    g.bench_function("posed_bank", |b| b.iter(|| Bank::posed(110.0, shape)));
    // The 20 jet points' banks of a calibrated face turning (one per surface turn in
    // use, 9 on the learned depth pattern), every one rebuilt: the two poses alternate,
    // 6° of yaw apart.
    let turns = surface::turns(&ModelJets::builtin().unwrap().mean_layout());
    let mut banks = PointBanks::default();
    let poses = [20.0f32, 26.0].map(|yaw_deg| {
        facecast_protocol::pose::rotation(facecast_protocol::Pose {
            roll_deg: 8.0,
            pitch_deg: -5.0,
            yaw_deg,
        })
    });
    let mut n = 0usize;
    g.bench_function("point_banks_all_rebuilt", |b| {
        b.iter(|| {
            n += 1;
            banks.pose(110.0, poses[n % 2], &turns, true)
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

//! The model-jet file is what `facecast-sender learn-jets` makes, from subjects no
//! shipped script uses.

use facecast_sender::learn::{TRAINING_SEEDS, learn_model_jets};
use facecast_track::ModelJets;

#[test]
fn the_shipped_model_jets_are_what_learn_jets_rebuilds() {
    let rebuilt = learn_model_jets(TRAINING_SEEDS).unwrap();
    let shipped = ModelJets::builtin().unwrap();
    assert_eq!(
        rebuilt.faces.len(),
        shipped.faces.len(),
        "track/data/model_jets.json is stale: run `facecast-sender learn-jets`"
    );
    let json = rebuilt.to_json();
    assert_eq!(
        ModelJets::from_json(&json).unwrap(),
        shipped,
        "track/data/model_jets.json is stale: run `facecast-sender learn-jets`"
    );
}

#[test]
fn no_shipped_script_uses_a_training_subject() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../sim/scripts");
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let script = facecast_sim::script::Script::parse(&std::fs::read_to_string(&path).unwrap()).unwrap();
        if let Some(seed) = script.subject.seed
            && script.subject.preset.is_none()
        {
            assert!(
                !TRAINING_SEEDS.contains(&seed),
                "{} uses training subject {seed}",
                path.display()
            );
        }
    }
}

#[test]
fn the_trackers_eyeball_radius_is_the_training_subjects() {
    // `TrackerConfig::eyeball_radius_mm` (at the generic 63 mm inter-pupil distance) is
    // the training subjects' mean distance from the eyeball's centre to the pupil, over
    // their inter-pupil distance — learned like the depth pattern, from subjects no
    // shipped script uses.
    let mut ratios = Vec::new();
    for seed in TRAINING_SEEDS {
        let sim =
            facecast_sim::simulator::Simulator::new(facecast_sender::learn::training_script(seed).unwrap())
                .unwrap();
        let head = sim.head();
        let pupil = |e: usize| head.neutral[head.features[10 + e] as usize];
        let ipd = pupil(0).distance(pupil(1));
        for e in 0..2 {
            ratios.push(pupil(e).distance(head.eyes[e].centre) / ipd);
        }
    }
    let mean = ratios.iter().sum::<f32>() / ratios.len() as f32;
    let generic_ipd = facecast_protocol::Calibration::generic().ipd;
    let radius = facecast_track::TrackerConfig::default().eyeball_radius_mm;
    eprintln!(
        "training subjects: eyeball radius {:.4} ipd = {:.2} mm at {generic_ipd} mm (range {:.4}–{:.4}); the tracker's {radius}",
        mean,
        mean * generic_ipd,
        ratios.iter().copied().fold(f32::INFINITY, f32::min),
        ratios.iter().copied().fold(0.0, f32::max)
    );
    assert!(
        (radius - mean * generic_ipd).abs() < 0.1,
        "TrackerConfig::eyeball_radius_mm {radius} is not the training subjects' {:.2}",
        mean * generic_ipd
    );
}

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

//! Where a brow's dark band fades against its true outer end, on the training subjects
//! (never the test scripts): the figures behind `facecast_track::features::BROW_FADE_BEYOND`.

use facecast_track::features::brow_fade_end;

mod training_common;

#[test]
#[ignore = "diagnostics: prints the brows' fade against truth on the training subjects; run with --ignored --nocapture"]
fn fade_beyond_the_outer_end_on_training_subjects() {
    let mut along: [Vec<f32>; 2] = [Vec::new(), Vec::new()];
    for (seed, pyr, tp, ipd) in training_common::frames() {
        let p = |i: usize| tp[i];
        for (side, (o, mid, inner)) in [(0usize, 1usize, 2usize), (5, 4, 3)].into_iter().enumerate() {
            let dir = (p(o) - p(inner)).normalize();
            // The raw fade: no offset subtracted, no gate. A start off the true outer end
            // (by more than the gate) lets the fade through whatever it says.
            let start = p(o) - 0.05 * ipd * dir;
            let Some(e) = brow_fade_end(&pyr, p(inner), p(mid), start, ipd, side) else {
                println!("seed {seed} side {side}: no fade within reach");
                continue;
            };
            // brow_fade_end returns start + 0.5·(fade − beyond − start); undo it.
            let fade =
                start + 2.0 * (e - start) + facecast_track::features::BROW_FADE_BEYOND[side] * ipd * dir;
            let a = (fade - p(o)).dot(dir) / ipd;
            println!(
                "seed {seed} side {side}: fade {:+.1} px beyond the outer end ({a:+.4} ipd)",
                a * ipd
            );
            along[side].push(a);
        }
    }
    for (side, v) in along.iter().enumerate() {
        let n = v.len() as f32;
        let m = v.iter().sum::<f32>() / n;
        let sd = (v.iter().map(|a| (a - m).powi(2)).sum::<f32>() / n).sqrt();
        println!("side {side}: mean {m:+.4} ipd, sd {sd:.4} ipd over {n} subjects");
        assert!(n >= 8.0, "the fade was found on too few training subjects");
    }
}

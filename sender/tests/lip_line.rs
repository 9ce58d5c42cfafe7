//! Where the dark line between the lips runs against the true mouth corners, on the
//! training subjects (never the test scripts): the figures behind
//! `facecast_track::features::LIP_LINE_GATE` (three times the spread printed here).

use facecast_track::features::lip_line_offset;

mod training_common;

#[test]
#[ignore = "diagnostics: prints the lip line's offset from the true corners on the training subjects; run with --ignored --nocapture"]
fn lip_line_against_the_true_corners_on_training_subjects() {
    let mut off: [Vec<f32>; 2] = [Vec::new(), Vec::new()];
    for (seed, pyr, tp, ipd) in training_common::frames() {
        let p = |i: usize| tp[i];
        for (side, (c, o)) in [(14usize, 18usize), (18, 14)].into_iter().enumerate() {
            let Some(d) = lip_line_offset(&pyr, p(c), p(o), ipd) else {
                println!("seed {seed} side {side}: no line");
                continue;
            };
            println!(
                "seed {seed} side {side}: line {d:+.2} px below the true corner ({:+.4} ipd)",
                d / ipd
            );
            off[side].push(d / ipd);
        }
    }
    for (side, v) in off.iter().enumerate() {
        let n = v.len() as f32;
        let m = v.iter().sum::<f32>() / n;
        let sd = (v.iter().map(|a| (a - m).powi(2)).sum::<f32>() / n).sqrt();
        println!("side {side}: mean {m:+.4} ipd, sd {sd:.4} ipd over {n} subjects");
        // The left line is darker than its lips by 4 grey levels on only 4 of the 10.
        assert!(n >= 4.0, "the line was found on too few training subjects");
    }
}

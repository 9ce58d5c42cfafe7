//! A brow middle's place across the brow from its dark band (`features::brow_band_centre`)
//! against the truth, on the training subjects (never the test scripts): where the
//! calibration's brow middles go (`features::brow_middle_on_band`), and the source of its
//! constants (`BROW_BAND_BELOW`, `BROW_BAND_GATE`). Prints the offsets with
//! `--nocapture`.

use facecast_track::features::brow_band_centre;

mod training_common;

#[test]
fn the_brow_band_middle_finds_the_true_middles_of_the_training_subjects() {
    let mut off: Vec<f32> = Vec::new();
    for (seed, pyr, tp, ipd) in training_common::frames() {
        for (c, a, b) in [(1usize, 0usize, 2usize), (4, 3, 5)] {
            let n = (tp[b] - tp[a]).normalize().perp();
            // From the truth and from starts up to 4 px off across the brow (the jets'
            // misses on the shipped scripts were up to 3 px).
            for shift in [-4.0f32, -2.0, 0.0, 2.0, 4.0] {
                let t = brow_band_centre(&pyr.levels[0], tp[c] + shift * n, n, 0.18 * ipd, 5.0)
                    .unwrap_or_else(|| panic!("seed {seed} point {c} from {shift:+} px: no band"));
                let d = shift + t;
                if shift == 0.0 {
                    println!(
                        "seed {seed} point {c}: band middle {d:+.2} px down the face from the truth ({:+.4} ipd)",
                        d / ipd
                    );
                    off.push(d / ipd);
                }
                assert!(
                    d.abs() < 1.2,
                    "seed {seed} point {c} from {shift:+} px: the band's middle {d:+.2} px off"
                );
            }
        }
    }
    let n = off.len() as f32;
    let m = off.iter().sum::<f32>() / n;
    let sd = (off.iter().map(|a| (a - m).powi(2)).sum::<f32>() / n).sqrt();
    println!("mean {m:+.4} ipd, sd {sd:.4} ipd over {n} brows");
    assert!(
        m.abs() < 0.005,
        "the band reads the middles {m:+.4} ipd off on average"
    );
}

//! The lips' proportions on the training subjects (never the test scripts): how well the
//! bunch's mean layout's ratio of upper to lower lip thickness puts the true upper lip
//! from the true lower lip and mouth corners, against how far the bunch's own detection
//! puts it; and the lower lips' thickness relative to the mean layout's. The figures
//! behind `facecast_track::features::LIP_PROPORTION_GATE` and `LIP_LOWER_RANGE`.

use facecast_protocol::NUM_POINTS;
use facecast_sim::simulator::Simulator;
use facecast_track::ModelJets;
use facecast_track::features::{CONTOUR, contour_index, detect, layout_guess, lip_line_ends};
use facecast_track::gabor::Bank;
use glam::Vec2;

mod training_common;

/// Offset of mid-lip point `i` from its foot on the corners' line, along the line's
/// normal (down the face), written here apart from the tracker's own.
fn offset(points: &[Vec2; NUM_POINTS], params: &[f32; 8], i: usize) -> f32 {
    let k = contour_index(i).expect("a mid-lip point");
    let (_, a, b) = CONTOUR[k];
    let ab = points[b] - points[a];
    let n = ab.normalize().perp();
    (points[i] - (points[a] + params[k] * ab)).dot(n)
}

fn sd(v: &[f32]) -> (f32, f32) {
    let m = v.iter().sum::<f32>() / v.len() as f32;
    (
        m,
        (v.iter().map(|a| (a - m).powi(2)).sum::<f32>() / v.len() as f32).sqrt(),
    )
}

#[test]
#[ignore = "diagnostics: prints the lips' proportions on the training subjects; run with --ignored --nocapture"]
fn lip_proportions_on_training_subjects() {
    let model = ModelJets::builtin().unwrap();
    let lay: [Vec2; NUM_POINTS] = std::array::from_fn(|i| Vec2::from(model.layout[i]));
    let params = model.contour.0;
    let (mut by_ratio, mut by_bunch, mut lower) = (Vec::new(), Vec::new(), Vec::new());
    let mut by_detected = Vec::new();
    let (mut by_sides, mut by_sides_detected) = (Vec::new(), Vec::new());
    for (seed, pyr, truth, ipd) in training_common::frames() {
        let guess = layout_guess([truth[10], truth[11]], &model.mean_layout());
        let (found, _) = detect(&pyr, &Bank::for_ipd(ipd), &guess, &model, 0.15 * ipd);
        let mut line = format!("seed {seed}:");
        for (up, low) in [(15usize, 21usize), (16, 20), (17, 19)] {
            let ratio = offset(&lay, &params, up) / offset(&lay, &params, low);
            let want = offset(&truth, &params, low) * ratio;
            let e_ratio = (want - offset(&truth, &params, up)) / ipd;
            by_ratio.push(e_ratio);
            lower.push(offset(&truth, &params, low) / ipd / offset(&lay, &params, low));
            // The detection here already applies the proportion where the bunch strayed
            // past the gate; its error is the tracker's at the start.
            let e_found = (offset(&found, &params, up) - offset(&truth, &params, up)) / ipd;
            by_bunch.push(e_found);
            // The proportion as the detection applies it: from the detected corners moved
            // onto the lips' dark line and the detected lower lip.
            let ends = lip_line_ends(&pyr, &found, ipd);
            let want_found = offset(&ends, &params, low) * ratio;
            let mut t = ends;
            t[up] = truth[up];
            let e_det = (want_found - offset(&t, &params, up)) / ipd;
            let rel = offset(&ends, &params, low) / ipd / offset(&lay, &params, low);
            let (lo, hi) = facecast_track::features::LIP_LOWER_RANGE;
            if (lo..=hi).contains(&rel) {
                by_detected.push(e_det);
            }
            line += &format!(
                "  {up}: proportion {e_ratio:+.4} (from the detection {e_det:+.4}) detected {e_found:+.4} ipd"
            );
        }
        // The upper lip's middle from its sides (`upper_lip_middle_by_sides`): from the
        // truth, and from the detection's sides on the lips' line.
        let sides = |p: &[Vec2; NUM_POINTS]| (offset(p, &params, 15) + offset(p, &params, 17)) / 2.0;
        let mid_ratio = offset(&lay, &params, 16) / sides(&lay);
        let e_mid_true = (sides(&truth) * mid_ratio - offset(&truth, &params, 16)) / ipd;
        by_sides.push(e_mid_true);
        let ends = lip_line_ends(&pyr, &found, ipd);
        let mut t = ends;
        t[16] = truth[16];
        let e_mid_det = (sides(&ends) * mid_ratio - offset(&t, &params, 16)) / ipd;
        // As the tracker takes it: only from two sides that agree.
        let spread = (offset(&ends, &params, 15) - offset(&ends, &params, 17)).abs() / ipd;
        if spread <= facecast_track::features::LIP_MIDDLE_GATE {
            by_sides_detected.push(e_mid_det);
        }
        line += &format!("  16 by its sides {e_mid_true:+.4} (from the detection {e_mid_det:+.4})");
        println!("{line}");
    }
    let (m, s) = sd(&by_sides);
    println!("upper lip's middle by its sides: mean {m:+.4} ipd, sd {s:.4}");
    let (m, s) = sd(&by_sides_detected);
    let worst = by_sides_detected.iter().fold(0.0f32, |a, &v| a.max(v.abs()));
    println!(
        "upper lip's middle by its sides from the detection (sides agreeing within LIP_MIDDLE_GATE, {} subjects): mean {m:+.4} ipd, sd {s:.4}, worst {worst:.4}",
        by_sides_detected.len()
    );
    let (m, s) = sd(&by_ratio);
    println!(
        "upper lip by the proportion: mean {m:+.4} ipd, sd {s:.4} over {} points",
        by_ratio.len()
    );
    let (md, sdd) = sd(&by_detected);
    let worst = by_detected.iter().fold(0.0f32, |a, &v| a.max(v.abs()));
    println!(
        "upper lip by the proportion from the detection (lower lips within LIP_LOWER_RANGE, {} points): mean {md:+.4} ipd, sd {sdd:.4}, worst {worst:.4}",
        by_detected.len()
    );
    let (mb, sb) = sd(&by_bunch);
    println!("upper lip as detected: mean {mb:+.4} ipd, sd {sb:.4}");
    let (lo, hi) = lower
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    println!("lower lip thickness / mean layout's: {lo:.3} .. {hi:.3}");
    // The proportion is the tighter of the two, or the gate's reasoning does not hold.
    assert!(
        s < sb,
        "the proportion ({s:.4}) is no tighter than the detection ({sb:.4})"
    );
    // The gate is more than twice the proportion's worst error as the detection takes it.
    assert!(
        2.0 * worst < facecast_track::features::LIP_PROPORTION_GATE,
        "the proportion from the detection strays {worst:.4} ipd: LIP_PROPORTION_GATE is too tight"
    );
    assert!(
        facecast_track::features::LIP_LOWER_RANGE.0 <= lo
            && hi <= facecast_track::features::LIP_LOWER_RANGE.1,
        "a training lower lip outside LIP_LOWER_RANGE"
    );
}

#[test]
#[ignore = "diagnostics: the dark field's profile across the lips' middle on a script's first frame, with the true and detected points; LIP_SCRIPT=NAME (default fast_motion); run with --ignored --nocapture"]
fn lip_profile_of_a_script() {
    use facecast_sim::script::Script;
    let name = std::env::var("LIP_SCRIPT").unwrap_or_else(|_| "fast_motion".into());
    let path = format!("{}/../sim/scripts/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    let script = Script::parse(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let shape = facecast_sim::subject::shape_params(&script.subject).unwrap();
    println!(
        "{name}: lip albedo {:.3}, skin {:.3}, lip fullness {:.2}",
        shape.reflectance.lip, shape.reflectance.skin, shape.lip_fullness
    );
    let mut sim = Simulator::new(script).unwrap();
    let (pyr, truth, ipd) = training_common::frame(&mut sim, 0);
    let model = ModelJets::builtin().unwrap();
    let guess = layout_guess([truth[10], truth[11]], &model.mean_layout());
    let (found, _) = detect(&pyr, &Bank::for_ipd(ipd), &guess, &model, 0.15 * ipd);
    println!(
        "upper lip (16) true y {:.1}, guessed {:.1}, detected {:.1}; corners' mean y {:.1}; lower lip (20) true {:.1}, detected {:.1}; subnasale-to-upper-lip {:.3} ipd",
        truth[16].y,
        guess[16].y,
        found[16].y,
        (truth[14].y + truth[18].y) / 2.0,
        truth[20].y,
        found[20].y,
        (truth[16].y - (truth[12].y + truth[13].y) / 2.0) / ipd
    );
    // Level 1 of the pyramid (the dark field, 2 px a pixel), bilinear, over ±4 px along.
    let sample = |p: Vec2| dark_field_at(&pyr.levels[0], p);
    let mut y = truth[12].y.round();
    while y <= truth[20].y + 4.0 {
        let v = (-4..=4)
            .map(|a| sample(Vec2::new(truth[16].x + a as f32, y)))
            .sum::<f32>()
            / 9.0;
        println!("y {y:.0}: {v:.0}");
        y += 1.0;
    }
}

/// The dark field down through the true lower lip's centre (point 20), from the upper
/// lip's centre to 16 px below, at frames of a shipped script (`LIP_SCRIPT`, default
/// `default`; `LIP_FRAMES`, comma-separated): offsets from the true point, grey levels.
/// The figures behind `facecast_track::mouth::valley` (docs/tracker.md, "The open lower
/// lip at the shading's valley"). A diagnostic: it asserts nothing.
#[test]
#[ignore = "diagnostic: LIP_SCRIPT=default LIP_FRAMES=10,255 cargo test --release -p facecast-sender --test lip_proportion lower_lip_profile -- --ignored --nocapture"]
fn lower_lip_profile() {
    use facecast_sim::script::Script;
    let name = std::env::var("LIP_SCRIPT").unwrap_or_else(|_| "default".into());
    let frames: Vec<u64> = std::env::var("LIP_FRAMES")
        .unwrap_or_else(|_| "10,225,240,255".into())
        .split(',')
        .map(|s| s.parse().unwrap())
        .collect();
    let path = format!("{}/../sim/scripts/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    let script = Script::parse(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let mut sim = Simulator::new(script).unwrap();
    for n in frames {
        let (pyr, truth, ipd) = training_common::frame(&mut sim, n);
        let sample = |p: Vec2| dark_field_at(&pyr.levels[0], p);
        let cm = (truth[14] + truth[18]) / 2.0;
        println!(
            "frame {n}: ipd {ipd:.1}; corners' mean y {:.1}; 16 y {:.1}; 20 ({:.1}, {:.1}); 20 below corners {:.1} px",
            cm.y,
            truth[16].y,
            truth[20].x,
            truth[20].y,
            truth[20].y - cm.y
        );
        let mut y = truth[16].y.round();
        let mut line = String::new();
        while y <= truth[20].y + 16.0 {
            let v = (-2..=2)
                .map(|a| sample(Vec2::new(truth[20].x + a as f32 * 2.0, y)))
                .sum::<f32>()
                / 5.0;
            line += &format!(
                "{:.0}:{v:.0}{} ",
                y - truth[20].y,
                if (y - truth[20].y).abs() < 0.5 { "*" } else { "" }
            );
            y += 1.0;
        }
        println!("{line}");
    }
}

/// The dark field's level `l` at image point `p`, bilinear (clamped to the level).
fn dark_field_at(l: &facecast_track::fields::Level, p: Vec2) -> f32 {
    let x = ((p.x - l.origin_x) / l.step).clamp(0.0, l.width as f32 - 1.001);
    let y = ((p.y - l.origin_y) / l.step).clamp(0.0, l.height as f32 - 1.001);
    let (i, j) = (x.floor() as usize, y.floor() as usize);
    let (fx, fy) = (x - i as f32, y - j as f32);
    let d = |a: usize, b: usize| l.data[b * l.width + a];
    (d(i, j) * (1.0 - fx) + d(i + 1, j) * fx) * (1.0 - fy)
        + (d(i, j + 1) * (1.0 - fx) + d(i + 1, j + 1) * fx) * fy
}

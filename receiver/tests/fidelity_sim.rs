//! MP → AP fidelity against the simulated camera's 3D truth over the shipped scripts
//! (issue 5, "Measured and asserted"), with the simulator's true 2D points sent
//! through the 64-byte codec, so the receiver sees what a perfect tracker would send.
//!
//! The simulator projects through a pinhole camera. The paper's inversion is weak
//! perspective, so its figure includes that approximation; the pinhole inversion is
//! scored beside it.

use std::path::PathBuf;

use facecast_protocol::GrayFrame;
use facecast_protocol::record::FrameRecord;
use facecast_receiver::animate::Pinhole;
use facecast_receiver::eval::{ApErrorReport, EvalConfig, ap_error_true_points};
use facecast_sim::camera::Camera;
use facecast_sim::script::Script;
use facecast_sim::simulator::Simulator;

fn scripts() -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../sim/scripts");
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

/// Every `stride`-th frame's truth of a script, and the simulator's camera.
fn truth(path: &PathBuf, stride: u64) -> (Vec<FrameRecord>, Camera) {
    let script = Script::parse(&std::fs::read_to_string(path).unwrap()).unwrap();
    let mut sim = Simulator::new(script).unwrap();
    let n = sim.frame_count();
    let cam = *sim.camera();
    let mut frame = GrayFrame::new(cam.width, cam.height);
    (
        (0..n)
            .step_by(stride as usize)
            .map(|k| sim.render_into(k, &mut frame))
            .collect(),
        cam,
    )
}

/// How the receiver inverts the camera.
#[derive(Clone, Copy, PartialEq)]
enum Inversion {
    /// The paper's: weak perspective about the eye corners (`T_z = 0`), with the
    /// calibration a tracker measures on a frontal, neutral image.
    Paper,
    /// The sender's pinhole camera known, with a metric (3D) calibration.
    Pinhole,
}

struct Scored {
    name: String,
    report: ApErrorReport,
}

fn score(scripts: &[(String, Vec<FrameRecord>, Camera)], how: Inversion) -> Vec<Scored> {
    scripts
        .iter()
        .filter(|(_, truth, _)| truth.iter().any(|r| r.face))
        .map(|(name, truth, cam)| {
            let cfg = EvalConfig {
                camera: (how == Inversion::Pinhole).then(|| Pinhole {
                    focal_px: cam.focal_px,
                    principal: cam.centre.to_array(),
                }),
                ..EvalConfig::default()
            };
            Scored {
                name: name.clone(),
                report: ap_error_true_points(truth, &cfg).unwrap(),
            }
        })
        .collect()
}

/// Point-weighted mean over scripts, and the expressive-frame means (ours, neutral).
fn totals(all: &[Scored]) -> (f64, usize, f64, f64) {
    let n: usize = all.iter().map(|s| s.report.points).sum();
    let mean = all
        .iter()
        .map(|s| s.report.ap_error_iod_mean * s.report.points as f64)
        .sum::<f64>()
        / n as f64;
    let ex: usize = all.iter().map(|s| s.report.expressive_frames).sum();
    let w = |f: fn(&ApErrorReport) -> f64| {
        all.iter()
            .map(|s| f(&s.report) * s.report.expressive_frames as f64)
            .sum::<f64>()
            / ex.max(1) as f64
    };
    (
        mean,
        ex,
        w(|r| r.expressive_iod_mean),
        w(|r| r.expressive_baseline_iod_mean),
    )
}

fn print(title: &str, all: &[Scored]) {
    println!("{title}");
    for s in all {
        let r = &s.report;
        let regions: Vec<String> = r.per_region.iter().map(|(k, v)| format!("{k} {v:.4}")).collect();
        println!(
            "  {:>16}: {:.4} (neutral {:.4}), {} frames; expressive {}: {:.4} vs {:.4}; {}",
            s.name,
            r.ap_error_iod_mean,
            r.baseline_iod_mean,
            r.frames,
            r.expressive_frames,
            r.expressive_iod_mean,
            r.expressive_baseline_iod_mean,
            regions.join(", ")
        );
    }
    let (mean, ex, ours, neutral) = totals(all);
    println!(
        "  all scripts: ap_error_iod_mean {mean:.4}; {ex} expressive frames: {ours:.4} vs neutral {neutral:.4}"
    );
    // Per region over all scripts, weighted by each script's scored frames.
    let mut regions: std::collections::BTreeMap<&str, (f64, f64, f64)> = Default::default();
    for s in all {
        for (k, v) in &s.report.per_region {
            let e = regions.entry(k.as_str()).or_default();
            e.0 += v * s.report.frames as f64;
            e.1 += s.report.baseline_per_region[k] * s.report.frames as f64;
            e.2 += s.report.frames as f64;
        }
    }
    let line: Vec<String> = regions
        .iter()
        .map(|(k, (e, b, n))| format!("{k} {:.4} (neutral {:.4})", e / n, b / n))
        .collect();
    println!("  per region, all scripts: {}", line.join(", "));
}

#[test]
fn ap_error_with_true_points_meets_the_goal_on_every_shipped_script() {
    let scripts: Vec<(String, Vec<FrameRecord>, Camera)> = scripts()
        .iter()
        .map(|p| {
            let (truth, cam) = truth(p, 2);
            (p.file_stem().unwrap().to_string_lossy().to_string(), truth, cam)
        })
        .collect();
    assert!(
        scripts.len() >= 8,
        "the shipped scripts were found: {}",
        scripts.len()
    );

    let paper = score(&scripts, Inversion::Paper);
    print(
        "weak perspective (the paper's T_z = 0), image calibration:",
        &paper,
    );
    let pinhole = score(&scripts, Inversion::Pinhole);
    print("the sender's pinhole known, metric calibration:", &pinhole);

    // The goal, ≤ 3 % of the IPD within ±30°, holds either way and on every script.
    for s in paper.iter().chain(&pinhole) {
        assert!(s.report.ap_error_iod_mean <= 0.03, "{}: {:?}", s.name, s.report);
    }
    // Threefold better than a neutral avatar on expressive frames: the paper's
    // inversion misreads a 600 mm pinhole's perspective under rotation by about 1.4 %
    // of the IPD whatever the expression, which a neutral avatar's error on these
    // frames (about 1.9 %) does not exceed threefold; with the camera known it does.
    let (_, ex, ours, neutral) = totals(&pinhole);
    assert!(ex > 100, "expressive frames: {ex}");
    assert!(ours * 3.0 <= neutral, "pinhole: {ours} vs neutral {neutral}");
    let (_, _, paper_ours, _) = totals(&paper);
    assert!(
        paper_ours < neutral,
        "the paper's inversion still beats a neutral avatar: {paper_ours}"
    );
}

//! `facecast sweep`: the demo's call through the impairment relay at a ladder of loss
//! rates and with jitter, one call per point, and the curve of what the receiver showed
//! (error) and when (latency) against loss. Writes `sweep.json`, `sweep.csv` and
//! `robustness_sweep.png` into the output directory (`docs/robustness.md`).

use std::path::{Path, PathBuf};

use anyhow::Context;
use facecast_session::Impairment;
use serde::Serialize;

use crate::demo::{DemoOptions, DemoReport, run_demo};
use crate::plot::{Canvas, nice_ceiling};

/// What to sweep.
#[derive(Clone, Debug)]
pub struct SweepOptions {
    /// Where the tables, the plot and each call's files go.
    pub out: PathBuf,
    /// Frames per call (at 30 fps).
    pub frames: u64,
    /// Seed of the relay's draws.
    pub seed: u64,
    /// Keep quinn's congestion control as it is (no floor under the window).
    pub quinn_congestion: bool,
}

/// The points: (loss, delay ms, jitter ms). Loss on both directions.
pub const POINTS: [(f64, f64, f64); 9] = [
    (0.0, 0.0, 0.0),
    (0.05, 0.0, 0.0),
    (0.1, 0.0, 0.0),
    (0.2, 0.0, 0.0),
    (0.35, 0.0, 0.0),
    (0.5, 0.0, 0.0),
    (0.0, 80.0, 40.0),
    (0.2, 80.0, 40.0),
    (0.5, 80.0, 40.0),
];

/// One call of the sweep.
#[derive(Clone, Debug, Serialize)]
pub struct SweepRow {
    /// Loss probability, each way.
    pub loss: f64,
    /// One-way delay, ms.
    pub delay_ms: f64,
    /// ± jitter, ms.
    pub jitter_ms: f64,
    /// Mean AP error of what the receiver showed, % of the inter-pupil distance.
    pub shown_ap_error_pct: Option<f64>,
    /// The tracked AP error (sender side, independent of the network), %.
    pub tracked_ap_error_pct: Option<f64>,
    /// Capture to delivery into the receiver's pipeline, median, ms.
    pub latency_ms_p50: Option<f64>,
    /// The same, 99th percentile.
    pub latency_ms_p99: Option<f64>,
    /// Frames sent.
    pub sent: u64,
    /// Frames shown from their own packet.
    pub received: u64,
    /// Frames never shown from their own packet (lost or late).
    pub lost: u64,
    /// Of them, arrived late.
    pub late: u64,
    /// Frames concealed.
    pub concealed: u64,
    /// UDP datagrams the relay dropped on the way up.
    pub relay_dropped_up: u64,
    /// Wire kbit/s up (at the receiver, after loss).
    pub wire_kbps_up: f64,
    /// Wire kbit/s down.
    pub wire_kbps_down: f64,
    /// Frames handed to quinn.
    pub quic_frames_handed: u64,
    /// DATAGRAM frames quinn sent.
    pub quic_datagram_frames: u64,
    /// Packets quinn declared lost.
    pub quic_packets_lost: u64,
    /// Smallest congestion window seen, bytes.
    pub quic_min_cwnd: Option<u64>,
}

impl SweepRow {
    fn of(r: &DemoReport, (loss, delay_ms, jitter_ms): (f64, f64, f64)) -> SweepRow {
        SweepRow {
            loss,
            delay_ms,
            jitter_ms,
            shown_ap_error_pct: r.shown_ap_error_iod_mean.map(|v| v * 100.0),
            tracked_ap_error_pct: r.ap_error_iod_mean.map(|v| v * 100.0),
            latency_ms_p50: r.call.latency_ms_p50,
            latency_ms_p99: r.call.latency_ms_p99,
            sent: r.call.frames_sent.unwrap_or(0),
            received: r.call.frames_received,
            lost: r.call.frames_lost,
            late: r.call.frames_late,
            concealed: r.call.frames_concealed,
            relay_dropped_up: r.relay.as_ref().map_or(0, |x| x.up.dropped),
            wire_kbps_up: r.call.wire_kbps_up,
            wire_kbps_down: r.call.wire_kbps_down,
            quic_frames_handed: r.quic.frames_handed,
            quic_datagram_frames: r.quic.datagram_frames_sent,
            quic_packets_lost: r.quic.packets_lost,
            quic_min_cwnd: r.quic.min_cwnd_bytes,
        }
    }
}

/// The sweep's table.
#[derive(Clone, Debug, Serialize)]
pub struct SweepReport {
    /// Frames per call.
    pub frames: u64,
    /// The relay's seed.
    pub seed: u64,
    /// quinn's congestion control without facecast's floor.
    pub quinn_congestion: bool,
    /// One row per call.
    pub rows: Vec<SweepRow>,
    /// Where the files went.
    pub out: PathBuf,
}

/// Run every point, then write the JSON, CSV and plot.
///
/// # Errors
/// A call that fails, or a file that cannot be written.
pub fn run_sweep(
    opts: &SweepOptions,
    mut progress: impl FnMut(usize, &SweepRow),
) -> anyhow::Result<SweepReport> {
    std::fs::create_dir_all(&opts.out).with_context(|| format!("creating {}", opts.out.display()))?;
    let mut rows = Vec::new();
    for (k, &(loss, delay_ms, jitter_ms)) in POINTS.iter().enumerate() {
        let demo = DemoOptions {
            frames: Some(opts.frames),
            fps: 30.0,
            out: opts.out.join(format!("call-{k}")),
            avatar: "female".into(),
            stop: None,
            impairment: Some(Impairment {
                loss,
                delay_ms,
                jitter_ms,
                seed: opts.seed,
                ..Impairment::default()
            }),
            quinn_congestion: opts.quinn_congestion,
        };
        let r = run_demo(&demo)
            .with_context(|| format!("the call at {loss} loss, {delay_ms} ± {jitter_ms} ms"))?;
        let row = SweepRow::of(&r, (loss, delay_ms, jitter_ms));
        progress(k, &row);
        rows.push(row);
    }
    let report = SweepReport {
        frames: opts.frames,
        seed: opts.seed,
        quinn_congestion: opts.quinn_congestion,
        rows,
        out: opts.out.clone(),
    };
    let json = serde_json::to_string_pretty(&report)? + "\n";
    write(&opts.out.join("sweep.json"), json.as_bytes())?;
    write(&opts.out.join("sweep.csv"), csv(&report.rows).as_bytes())?;
    plot(&report.rows, &opts.out.join("robustness_sweep.png"))?;
    Ok(report)
}

fn write(p: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    std::fs::write(p, bytes).with_context(|| format!("writing {}", p.display()))
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or(String::new(), |v| format!("{v:.digits$}"))
}

fn csv(rows: &[SweepRow]) -> String {
    let mut s = String::from(
        "loss,delay_ms,jitter_ms,shown_ap_error_pct,tracked_ap_error_pct,latency_ms_p50,latency_ms_p99,\
         sent,received,lost,late,concealed,relay_dropped_up,wire_kbps_up,wire_kbps_down,\
         quic_frames_handed,quic_datagram_frames,quic_packets_lost,quic_min_cwnd\n",
    );
    for r in rows {
        s += &format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{:.2},{:.2},{},{},{},{}\n",
            r.loss,
            r.delay_ms,
            r.jitter_ms,
            opt(r.shown_ap_error_pct, 3),
            opt(r.tracked_ap_error_pct, 3),
            opt(r.latency_ms_p50, 1),
            opt(r.latency_ms_p99, 1),
            r.sent,
            r.received,
            r.lost,
            r.late,
            r.concealed,
            r.relay_dropped_up,
            r.wire_kbps_up,
            r.wire_kbps_down,
            r.quic_frames_handed,
            r.quic_datagram_frames,
            r.quic_packets_lost,
            r.quic_min_cwnd.map_or(String::new(), |v| v.to_string()),
        );
    }
    s
}

impl std::fmt::Display for SweepReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "facecast sweep: {} frames per call at 30 fps, seed {}{}",
            self.frames,
            self.seed,
            if self.quinn_congestion {
                ", quinn's congestion control without facecast's floor"
            } else {
                ""
            }
        )?;
        writeln!(
            f,
            "| loss | delay ± jitter | shown AP error | tracked AP error | latency p50 / p99 | sent | received | lost (late) | concealed | wire up / down kbit/s | quinn: handed / sent, min cwnd |"
        )?;
        writeln!(f, "|---|---|---|---|---|---|---|---|---|---|---|")?;
        for r in &self.rows {
            writeln!(
                f,
                "| {:.0} % | {} ± {} ms | {} % | {} % | {} / {} ms | {} | {} | {} ({}) | {} | {:.2} / {:.2} | {} / {}, {} B |",
                r.loss * 100.0,
                r.delay_ms,
                r.jitter_ms,
                opt(r.shown_ap_error_pct, 2),
                opt(r.tracked_ap_error_pct, 2),
                opt(r.latency_ms_p50, 1),
                opt(r.latency_ms_p99, 1),
                r.sent,
                r.received,
                r.lost,
                r.late,
                r.concealed,
                r.wire_kbps_up,
                r.wire_kbps_down,
                r.quic_frames_handed,
                r.quic_datagram_frames,
                r.quic_min_cwnd.map_or("–".into(), |v| v.to_string()),
            )?;
        }
        writeln!(
            f,
            "files: {0}/sweep.json, {0}/sweep.csv, {0}/robustness_sweep.png",
            self.out.display()
        )
    }
}

/// Two panels side by side: the shown AP error (%) against loss (%), and the latency
/// p50 (filled) and p99 (hollow) against loss; the calls without delay in blue, those
/// at 80 ± 40 ms in orange. Axes carry tick numbers in a small built-in digit font.
fn plot(rows: &[SweepRow], path: &Path) -> anyhow::Result<()> {
    let (w, h) = (1000usize, 420usize);
    let mut img = Canvas::new(w, h, [255; 3]);
    let series = |jittered: bool| -> Vec<&SweepRow> {
        rows.iter().filter(|r| (r.jitter_ms > 0.0) == jittered).collect()
    };
    let blue = [31, 119, 180];
    let orange = [255, 127, 14];
    let err_max = rows
        .iter()
        .filter_map(|r| r.shown_ap_error_pct)
        .fold(1.0f64, f64::max);
    let err_top = (err_max * 1.2).ceil();
    let lat_max = rows
        .iter()
        .filter_map(|r| r.latency_ms_p99)
        .fold(10.0f64, f64::max);
    let lat_top = nice_ceiling(lat_max * 1.1);
    let panels = [
        Panel::new(60, 20, 420, 340, 50.0, err_top),
        Panel::new(560, 20, 420, 340, 50.0, lat_top),
    ];
    for p in &panels {
        p.axes(&mut img);
    }
    for (jittered, colour) in [(false, blue), (true, orange)] {
        let s = series(jittered);
        let pts = |f: &dyn Fn(&SweepRow) -> Option<f64>, p: &Panel| -> Vec<(i64, i64)> {
            s.iter()
                .filter_map(|r| f(r).map(|v| p.at(r.loss * 100.0, v)))
                .collect()
        };
        let e = pts(&|r| r.shown_ap_error_pct, &panels[0]);
        img.polyline(&e, colour, 2);
        for &(x, y) in &e {
            img.dot(x, y, 4, colour, true);
        }
        let p50 = pts(&|r| r.latency_ms_p50, &panels[1]);
        let p99 = pts(&|r| r.latency_ms_p99, &panels[1]);
        img.polyline(&p50, colour, 2);
        img.polyline(&p99, colour, 2);
        for &(x, y) in &p50 {
            img.dot(x, y, 4, colour, true);
        }
        for &(x, y) in &p99 {
            img.dot(x, y, 4, colour, false);
        }
    }
    img.write_png(path)
}

/// One plot's frame: pixel box and data ranges (x from 0, y from 0).
struct Panel {
    x0: i64,
    y0: i64,
    w: i64,
    h: i64,
    x_max: f64,
    y_max: f64,
}

impl Panel {
    fn new(x0: i64, y0: i64, w: i64, h: i64, x_max: f64, y_max: f64) -> Panel {
        Panel {
            x0,
            y0,
            w,
            h,
            x_max,
            y_max,
        }
    }

    fn at(&self, x: f64, y: f64) -> (i64, i64) {
        (
            self.x0 + (x / self.x_max * self.w as f64).round() as i64,
            self.y0 + self.h - (y / self.y_max * self.h as f64).round() as i64,
        )
    }

    fn axes(&self, img: &mut Canvas) {
        let black = [0, 0, 0];
        let grey = [220, 220, 220];
        for k in 0..=5 {
            let (x, _) = self.at(self.x_max * k as f64 / 5.0, 0.0);
            let (_, y) = self.at(0.0, self.y_max * k as f64 / 5.0);
            img.line((x, self.y0), (x, self.y0 + self.h), grey, 1);
            img.line((self.x0, y), (self.x0 + self.w, y), grey, 1);
            img.text(
                x - 6,
                self.y0 + self.h + 8,
                2,
                &format!("{}", (self.x_max * k as f64 / 5.0) as i64),
                black,
            );
            let label = fmt_tick(self.y_max * k as f64 / 5.0);
            img.text(self.x0 - 8 - 8 * label.len() as i64, y - 5, 2, &label, black);
        }
        img.line((self.x0, self.y0), (self.x0, self.y0 + self.h), black, 1);
        img.line(
            (self.x0, self.y0 + self.h),
            (self.x0 + self.w, self.y0 + self.h),
            black,
            1,
        );
    }
}

fn fmt_tick(v: f64) -> String {
    if (v - v.round()).abs() < 1e-9 {
        format!("{}", v.round() as i64)
    } else {
        format!("{v:.1}")
    }
}

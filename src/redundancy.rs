//! `facecast redundancy`: the redundancy mode (each datagram also carries the previous
//! frame's packet, `facecast_protocol::datagram`) measured against concealment alone
//! (issue 8, item 2), in-process and without a network.
//!
//! Per shipped script the simulated camera's truth is taken once; a perfect sender's
//! packets are encoded from its true 2D points (`facecast_receiver::eval`, as `facecast
//! eval`'s "true points" figure), so that only the link differs between the arms.
//! Each loss pattern drops the same datagrams, drawn from a seeded generator, in every
//! arm:
//! - **Bernoulli**: each datagram lost independently with probability `p`;
//! - **bursty**: the two-state Gilbert–Elliott channel (Gilbert 1960, Elliott 1963)
//!   with every datagram lost in the bad state and none in the good one, the mean
//!   burst `1 / P(bad → good)` and the stationary loss `P(good → bad) / (P(good → bad)
//!   + P(bad → good))` set to the target.
//!
//! The arms feed the receiver's real [`Pipeline`] (ordering, concealment) with each
//! datagram at its arrival instant (capture time plus a fixed delay) and score the
//! animation parameters the pipeline SHOWS at each frame's arrival (held, concealed
//! or easing frames included) against the 3D truth, relative to the inter-pupil
//! distance ([`shown_error`]):
//! - **conceal**: 64-byte datagrams, concealment alone;
//! - **redundancy**: 128-byte datagrams into the same pipeline, as shipped;
//! - **redundancy + playout**: what a receiver holding each frame one frame interval
//!   before showing it (a one-frame playout buffer, not built: it would add 33 ms of
//!   latency at 30 fps) would show: frame `n` is given to the pipeline at the arrival
//!   of datagram `n + 1`, if datagram `n` or the copy in `n + 1` came.

use std::time::{Duration, Instant};

use anyhow::Context;
use facecast_protocol::record::FrameRecord;
use facecast_protocol::{FrameDatagram, GrayFrame, NUM_POINTS, PACKET_LEN, encode};
use facecast_receiver::conceal::{ConcealConfig, FaceState};
use facecast_receiver::eval::{EvalConfig, params_from_truth, shown_error, true_points_calibration};
use facecast_receiver::{Avatar, Pipeline};
use facecast_session::relay::SplitMix64;
use facecast_sim::simulator::Simulator;
use serde::Serialize;

use crate::eval::NamedScript;

/// Arrival = capture time + this (any constant: only the spacing matters).
const PATH_DELAY: Duration = Duration::from_millis(20);

/// How datagrams are lost.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "model", rename_all = "snake_case")]
pub enum LossModel {
    /// Each datagram lost independently with probability `loss`.
    Bernoulli {
        /// Probability of loss.
        loss: f64,
    },
    /// Gilbert–Elliott: losses in bursts of mean length `mean_burst`, `loss` of all
    /// datagrams in the long run.
    Bursty {
        /// Stationary loss rate.
        loss: f64,
        /// Mean burst length, datagrams.
        mean_burst: f64,
    },
}

impl LossModel {
    /// The long-run loss rate.
    pub fn loss(&self) -> f64 {
        match *self {
            LossModel::Bernoulli { loss } | LossModel::Bursty { loss, .. } => loss,
        }
    }

    /// A short name for tables.
    pub fn label(&self) -> String {
        match *self {
            LossModel::Bernoulli { loss } => format!("Bernoulli {:.0} %", loss * 100.0),
            LossModel::Bursty { loss, mean_burst } => {
                format!("bursty {:.0} %, burst {mean_burst}", loss * 100.0)
            }
        }
    }

    /// Which of `n` datagrams are lost, from `seed`.
    pub fn drops(&self, n: usize, seed: u64) -> Vec<bool> {
        let mut rng = SplitMix64(seed);
        match *self {
            LossModel::Bernoulli { loss } => (0..n).map(|_| rng.unit() < loss).collect(),
            LossModel::Bursty { loss, mean_burst } => {
                let leave = 1.0 / mean_burst.max(1.0);
                let enter = (loss / (1.0 - loss).max(1e-9) * leave).min(1.0);
                let mut bad = rng.unit() < loss;
                (0..n)
                    .map(|_| {
                        let lost = bad;
                        bad = if bad {
                            rng.unit() >= leave
                        } else {
                            rng.unit() < enter
                        };
                        lost
                    })
                    .collect()
            }
        }
    }
}

/// The loss patterns of the table: 5, 20 and 50 %, independent and in bursts of 3.
pub fn conditions() -> Vec<LossModel> {
    let mut v: Vec<LossModel> = [0.05, 0.2, 0.5]
        .iter()
        .map(|&loss| LossModel::Bernoulli { loss })
        .collect();
    v.extend([0.05, 0.2, 0.5].iter().map(|&loss| LossModel::Bursty {
        loss,
        mean_burst: 3.0,
    }));
    v
}

/// How the receiver is fed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Arm {
    /// 64-byte datagrams, concealment alone.
    Conceal,
    /// 128-byte datagrams, as shipped.
    Redundancy,
    /// 128-byte datagrams behind a one-frame playout buffer (not built).
    RedundancyPlayout,
}

/// What one arm gave over the scripts.
#[derive(Clone, Debug, Default, Serialize)]
pub struct ArmResult {
    /// Frames sent.
    pub frames_sent: u64,
    /// Frames the pipeline delivered.
    pub frames_received: u64,
    /// Of those, recovered from a redundant copy.
    pub frames_recovered: u64,
    /// Frames never delivered (`frames_sent − frames_received`).
    pub frames_lost: u64,
    /// Mean front-view error of the APs shown, inter-pupil distances, over every
    /// scored point of every frame.
    pub ap_error_iod_mean: f64,
    /// Point scores.
    pub points: u64,
    /// The same mean over the frames whose own datagram was dropped only.
    pub dropped_frames_iod_mean: f64,
    /// Mean distance of the APs shown from those the receiver shows without loss, on
    /// the same points, inter-pupil distances: what the link alone costs, apart from
    /// the reconstruction error both share.
    pub deviation_iod_mean: f64,
}

/// One loss pattern.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// The pattern.
    pub loss: LossModel,
    /// Datagrams the pattern dropped, as a fraction.
    pub measured_loss: f64,
    /// Concealment alone.
    pub conceal: ArmResult,
    /// Redundancy, as shipped.
    pub redundancy: ArmResult,
    /// Redundancy behind a one-frame playout buffer.
    pub redundancy_playout: ArmResult,
    /// Without loss, the mean over the frames this pattern drops: the floor of
    /// `dropped_frames_iod_mean`.
    pub no_loss_dropped_frames_iod_mean: f64,
}

/// The whole measurement.
#[derive(Clone, Debug, Serialize)]
pub struct RedundancyReport {
    /// Scripts measured.
    pub scripts: Vec<String>,
    /// Frames per script at most (`None`: whole scripts).
    pub frames_per_script: Option<u64>,
    /// The seed of the loss patterns.
    pub seed: u64,
    /// No loss at all: the floor every arm shares.
    pub no_loss: ArmResult,
    /// The neutral avatar's error over the same points.
    pub neutral_iod_mean: f64,
    /// One row per loss pattern.
    pub rows: Vec<Row>,
    /// Payload at 30 fps without and with redundancy, kbit/s.
    pub payload_kbps_30fps: [f64; 2],
}

/// One script, ready to be sent: its truth, its calibration and its packets.
pub struct Prepared {
    name: String,
    truth: Vec<FrameRecord>,
    calib: facecast_protocol::Calibration,
    packets: Vec<[u8; PACKET_LEN]>,
}

impl Prepared {
    /// Frames (and packets).
    pub fn len(&self) -> usize {
        self.packets.len()
    }

    /// No frames.
    pub fn is_empty(&self) -> bool {
        self.packets.is_empty()
    }
}

/// Render the script's truth (at most `max_frames`) and encode a perfect sender's
/// packets from its true points.
///
/// # Errors
/// When the subject cannot be built or the truth lacks what the scoring needs.
pub fn prepare(named: &NamedScript, max_frames: Option<u64>) -> anyhow::Result<Prepared> {
    let mut sim = Simulator::new(named.script.clone())
        .with_context(|| format!("simulating the script `{}`", named.name))?;
    let n = max_frames.map_or(sim.frame_count(), |m| m.min(sim.frame_count()));
    let mut frame = GrayFrame::new(0, 0);
    let truth: Vec<FrameRecord> = (0..n).map(|k| sim.render_into(k, &mut frame)).collect();
    let cfg = EvalConfig::default();
    let calib = true_points_calibration(&truth, &cfg)
        .with_context(|| format!("the calibration of `{}`", named.name))?;
    let packets = params_from_truth(&truth, &calib)
        .with_context(|| format!("the truth of `{}`", named.name))?
        .iter()
        .map(|p| encode(p, &calib))
        .collect();
    Ok(Prepared {
        name: named.name.clone(),
        truth,
        calib,
        packets,
    })
}

/// Sums of one arm over one script.
#[derive(Default)]
struct Sums {
    sent: u64,
    received: u64,
    recovered: u64,
    err: f64,
    base: f64,
    points: u64,
    /// Per frame: the summed error and the points, when scored.
    frames: Vec<Option<(f64, usize)>>,
    /// Error and points over the frames `drops` marks.
    dropped: (f64, u64),
    /// The APs shown at each frame.
    shown: Vec<FaceState>,
    /// Summed distance from the lossless arm's APs, over `points`.
    deviation: f64,
}

/// Feed `script`'s packets, less those `drops` marks, into a fresh pipeline for
/// `avatar` as `arm` says, and score what it shows at each frame.
fn run_arm(
    p: &Prepared,
    drops: &[bool],
    arm: Arm,
    avatar: &Avatar,
    lossless: Option<&[FaceState]>,
) -> anyhow::Result<Sums> {
    let cfg = EvalConfig::default();
    let mut pipe = Pipeline::new(avatar.clone(), ConcealConfig::default());
    let t0 = Instant::now();
    pipe.push_calibration(p.calib.clone(), t0)
        .map_err(|e| anyhow::anyhow!("the calibration of `{}`: {e}", p.name))?;
    let n = p.packets.len();
    let arrival = |k: usize| {
        let us = p.truth[k].t_ms * 1e3;
        t0 + Duration::from_micros(us.max(0.0) as u64) + PATH_DELAY
    };
    let mut s = Sums {
        sent: n as u64,
        ..Sums::default()
    };
    for k in 0..n {
        // The instant frame `shown` is on screen.
        let (now, shown) = match arm {
            Arm::Conceal | Arm::Redundancy => {
                let now = arrival(k);
                if !drops[k] {
                    let d = match (arm, k) {
                        (Arm::Redundancy, k) if k > 0 => {
                            FrameDatagram::pair(&p.packets[k], &p.packets[k - 1])
                        }
                        _ => FrameDatagram::single(&p.packets[k]),
                    };
                    pipe.push_datagram(d.as_bytes(), now);
                }
                (now, k)
            }
            Arm::RedundancyPlayout => {
                // Frame k is shown one frame after it arrives, when datagram k + 1
                // (with k's copy) has had its chance too.
                let next_at = if k + 1 < n {
                    arrival(k + 1)
                } else {
                    arrival(k) + (arrival(k) - arrival(k.saturating_sub(1)))
                };
                let have = !drops[k] || (k + 1 < n && !drops[k + 1]);
                if have {
                    pipe.push_datagram(&p.packets[k], next_at);
                    s.recovered += u64::from(drops[k]);
                }
                (next_at, k)
            }
        };
        let state = pipe.state_at(now);
        let calib = pipe.calibration();
        let e = shown_error(&state.deltas, calib, &p.truth[shown], &cfg)?;
        if let Some(e) = e {
            if let Some(r) = lossless {
                let vis = p.truth[shown].valid.unwrap_or([true; NUM_POINTS]);
                s.deviation += (0..NUM_POINTS)
                    .filter(|&i| vis[i])
                    .map(|i| ((state.deltas[i] - r[shown].deltas[i]).truncate().length() / calib.ipd) as f64)
                    .sum::<f64>();
            }
            s.err += e.sum_iod;
            s.base += e.baseline_sum_iod;
            s.points += e.points as u64;
            if drops[k] {
                s.dropped.0 += e.sum_iod;
                s.dropped.1 += e.points as u64;
            }
        }
        s.frames.push(e.map(|e| (e.sum_iod, e.points)));
        s.shown.push(state);
    }
    let st = pipe.stats().order;
    s.received = st.delivered;
    if arm != Arm::RedundancyPlayout {
        s.recovered = st.recovered;
    }
    Ok(s)
}

/// The three arms over one loss pattern of one script, each with its deviation from
/// the lossless receiver.
#[derive(Clone, Debug, Serialize)]
pub struct Comparison {
    /// Concealment alone.
    pub conceal: ArmResult,
    /// Redundancy, as shipped.
    pub redundancy: ArmResult,
    /// Redundancy behind a one-frame playout buffer.
    pub redundancy_playout: ArmResult,
}

/// Run `p` through every arm with the datagrams `drops` marks lost.
///
/// # Errors
/// When the avatar cannot be built or the truth lacks what the scoring needs.
pub fn compare(p: &Prepared, drops: &[bool]) -> anyhow::Result<Comparison> {
    anyhow::ensure!(
        drops.len() == p.len(),
        "{} drops for {} frames",
        drops.len(),
        p.len()
    );
    let avatar = facecast_receiver::builtin::avatar("male").context("building the male avatar")?;
    let clean = run_arm(p, &vec![false; p.len()], Arm::Conceal, &avatar, None)?;
    let arm = |a| run_arm(p, drops, a, &avatar, Some(&clean.shown)).map(|s| pool(&[s]));
    Ok(Comparison {
        conceal: arm(Arm::Conceal)?,
        redundancy: arm(Arm::Redundancy)?,
        redundancy_playout: arm(Arm::RedundancyPlayout)?,
    })
}

fn pool(sums: &[Sums]) -> ArmResult {
    let sent: u64 = sums.iter().map(|s| s.sent).sum();
    let received: u64 = sums.iter().map(|s| s.received).sum();
    let points: u64 = sums.iter().map(|s| s.points).sum();
    ArmResult {
        frames_sent: sent,
        frames_received: received,
        frames_recovered: sums.iter().map(|s| s.recovered).sum(),
        frames_lost: sent.saturating_sub(received),
        ap_error_iod_mean: sums.iter().map(|s| s.err).sum::<f64>() / points.max(1) as f64,
        points,
        dropped_frames_iod_mean: sums.iter().map(|s| s.dropped.0).sum::<f64>()
            / sums.iter().map(|s| s.dropped.1).sum::<u64>().max(1) as f64,
        deviation_iod_mean: sums.iter().map(|s| s.deviation).sum::<f64>() / points.max(1) as f64,
    }
}

/// Measure every arm under every pattern of [`conditions`] over `scripts`, with loss
/// patterns drawn from `seed`; `progress` is called with each script's name.
///
/// # Errors
/// As [`prepare`], and when the avatar cannot be built.
pub fn measure(
    scripts: &[NamedScript],
    max_frames: Option<u64>,
    seed: u64,
    mut progress: impl FnMut(&str),
) -> anyhow::Result<RedundancyReport> {
    let avatar = facecast_receiver::builtin::avatar("male").context("building the male avatar")?;
    let conds = conditions();
    let mut no_loss = Vec::new();
    let mut per: Vec<[Vec<Sums>; 3]> = conds.iter().map(|_| Default::default()).collect();
    let (mut dropped, mut total) = (vec![0u64; conds.len()], 0u64);
    let mut floor = vec![(0.0f64, 0u64); conds.len()];
    for (si, named) in scripts.iter().enumerate() {
        progress(&named.name);
        let p = prepare(named, max_frames)?;
        let n = p.packets.len();
        total += n as u64;
        let clean = run_arm(&p, &vec![false; n], Arm::Conceal, &avatar, None)?;
        for (ci, c) in conds.iter().enumerate() {
            let drops = c.drops(n, seed ^ ((si as u64) << 32) ^ ci as u64);
            dropped[ci] += drops.iter().filter(|&&d| d).count() as u64;
            for (k, e) in clean.frames.iter().enumerate() {
                if let (true, Some((e, m))) = (drops[k], e) {
                    floor[ci].0 += e;
                    floor[ci].1 += *m as u64;
                }
            }
            for (ai, arm) in [Arm::Conceal, Arm::Redundancy, Arm::RedundancyPlayout]
                .into_iter()
                .enumerate()
            {
                per[ci][ai].push(run_arm(&p, &drops, arm, &avatar, Some(&clean.shown))?);
            }
        }
        no_loss.push(clean);
    }
    let base_points: u64 = no_loss.iter().map(|s| s.points).sum();
    let neutral = no_loss.iter().map(|s| s.base).sum::<f64>() / base_points.max(1) as f64;
    let rows = conds
        .iter()
        .zip(per)
        .zip(dropped)
        .zip(floor)
        .map(|(((c, [a, b, d]), k), fl)| Row {
            loss: *c,
            measured_loss: k as f64 / total.max(1) as f64,
            conceal: pool(&a),
            redundancy: pool(&b),
            redundancy_playout: pool(&d),
            no_loss_dropped_frames_iod_mean: fl.0 / fl.1.max(1) as f64,
        })
        .collect();
    let kbps = |bytes: usize| (bytes * 8 * 30) as f64 / 1000.0;
    Ok(RedundancyReport {
        scripts: scripts.iter().map(|s| s.name.clone()).collect(),
        frames_per_script: max_frames,
        seed,
        no_loss: pool(&no_loss),
        neutral_iod_mean: neutral,
        rows,
        payload_kbps_30fps: [kbps(PACKET_LEN), kbps(2 * PACKET_LEN)],
    })
}

impl std::fmt::Display for RedundancyReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let pct = |v: f64| format!("{:.3} %", v * 100.0);
        writeln!(
            f,
            "facecast redundancy: {} scripts, {} frames, seed {}; AP error of what the receiver shows, % of the inter-pupil distance",
            self.scripts.len(),
            self.no_loss.frames_sent,
            self.seed
        )?;
        writeln!(
            f,
            "  no loss {}, neutral avatar {}",
            pct(self.no_loss.ap_error_iod_mean),
            pct(self.neutral_iod_mean)
        )?;
        writeln!(
            f,
            "| loss | dropped | frames lost: conceal / redundancy (recovered) | error: conceal / redundancy / + playout | deviation from no loss: conceal / redundancy / + playout |"
        )?;
        writeln!(f, "|---|---|---|---|---|")?;
        for r in &self.rows {
            writeln!(
                f,
                "| {} | {:.1} % | {} / {} ({}) | {} / {} / {} | {} / {} / {} |",
                r.loss.label(),
                r.measured_loss * 100.0,
                r.conceal.frames_lost,
                r.redundancy.frames_lost,
                r.redundancy.frames_recovered,
                pct(r.conceal.ap_error_iod_mean),
                pct(r.redundancy.ap_error_iod_mean),
                pct(r.redundancy_playout.ap_error_iod_mean),
                pct(r.conceal.deviation_iod_mean),
                pct(r.redundancy.deviation_iod_mean),
                pct(r.redundancy_playout.deviation_iod_mean),
            )?;
        }
        writeln!(
            f,
            "  error: against the 3D truth; deviation: from what the same receiver shows without loss (the link's own cost)"
        )?;
        writeln!(
            f,
            "  payload at 30 fps: {:.2} kbit/s alone, {:.2} kbit/s with redundancy",
            self.payload_kbps_30fps[0], self.payload_kbps_30fps[1]
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loss_models_hit_their_rates_and_bursts() {
        let n = 200_000;
        let b = LossModel::Bernoulli { loss: 0.2 }.drops(n, 1);
        let rate = b.iter().filter(|&&d| d).count() as f64 / n as f64;
        assert!((rate - 0.2).abs() < 0.005, "{rate}");
        let g = LossModel::Bursty {
            loss: 0.2,
            mean_burst: 3.0,
        }
        .drops(n, 2);
        let rate = g.iter().filter(|&&d| d).count() as f64 / n as f64;
        assert!((rate - 0.2).abs() < 0.01, "{rate}");
        let bursts = g.windows(2).filter(|w| w[0] && !w[1]).count();
        let mean = g.iter().filter(|&&d| d).count() as f64 / bursts as f64;
        assert!((mean - 3.0).abs() < 0.1, "mean burst {mean}");
        assert_eq!(
            LossModel::Bernoulli { loss: 0.2 }.drops(100, 7),
            LossModel::Bernoulli { loss: 0.2 }.drops(100, 7)
        );
    }
}

//! Performances: what the simulated subject does, as a TOML script.
//!
//! A script names a subject, keyframes over time and conditions over intervals:
//!
//! ```toml
//! name = "smile"
//! duration_s = 6.0
//! seed = 7                      # sensor noise, exposure drift, subject texture
//! [subject]
//! preset = "female"             # "male", "female", or leave out and give `seed`
//! # seed = 12                   # a random subject
//! [subject.shape]               # overrides of the face model's shape parameters
//! face_width = 1.04
//!
//! [[key]]
//! t = 0.0
//! yaw = 0.0                     # degrees, signs of BRIEF.md
//! [[key]]
//! t = 2.0
//! smile = 0.9                   # expression channels, 0 neutral
//! gaze_yaw = 10.0
//!
//! [[blink]]
//! t = 3.0                       # start; eye = "both" | "right" | "left"
//!
//! [[condition]]
//! kind = "glasses"              # glasses | hand | low_light | noise
//! from = 1.0
//! to = 4.0
//! ```
//!
//! **Interpolation.** Each channel has its own track, made of the keys that name it;
//! a key that leaves a channel out does not pin it. Between two keys a channel moves
//! with an ease-in/ease-out cubic (`3s² − 2s³`, continuous velocity, zero at the keys);
//! before its first key and after its last it holds. A channel no key names stays
//! neutral (zero; the distance 600 mm).
//!
//! **Placement.** `x_mm`, `y_mm`, `distance_mm` place the midpoint of the eyeballs of
//! the frontal head in the camera frame; the head turns about a neck pivot
//! ([`crate::head::PIVOT_FROM_EYES_MM`]), as a real head does.

use std::collections::BTreeMap;

use serde::Deserialize;

/// The default performance compiled into the binary: a lively 20 s.
pub const DEFAULT_SCRIPT: &str = include_str!("../scripts/default.toml");

/// What can go wrong loading a script.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ScriptError {
    /// The TOML does not parse or does not have the script's shape.
    #[error("performance script: {0}")]
    Parse(#[from] toml::de::Error),
    /// A value is outside what the simulator can render.
    #[error("performance script: {0}")]
    Invalid(String),
}

/// The subject of a performance.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SubjectSpec {
    /// `"male"` or `"female"`; absent with `seed` for a random subject.
    pub preset: Option<String>,
    /// Seed of a random subject (used when `preset` is absent).
    pub seed: Option<u64>,
    /// Shape parameter overrides by name.
    #[serde(default)]
    pub shape: BTreeMap<String, f32>,
}

/// One keyframe: a time and any channels it pins.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)] // the fields are the channels listed in `Channel`
pub struct Key {
    /// Seconds from the start.
    pub t: f64,
    pub roll: Option<f32>,
    pub pitch: Option<f32>,
    pub yaw: Option<f32>,
    pub x_mm: Option<f32>,
    pub y_mm: Option<f32>,
    pub distance_mm: Option<f32>,
    pub jaw_open: Option<f32>,
    pub smile: Option<f32>,
    pub lip_stretch: Option<f32>,
    pub pucker: Option<f32>,
    pub brow_raise: Option<f32>,
    pub brow_frown: Option<f32>,
    pub blink_right: Option<f32>,
    pub blink_left: Option<f32>,
    pub gaze_yaw: Option<f32>,
    pub gaze_pitch: Option<f32>,
}

/// The animatable channels, in the order of [`State::channels`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[allow(missing_docs)]
pub enum Channel {
    Roll,
    Pitch,
    Yaw,
    XMm,
    YMm,
    DistanceMm,
    JawOpen,
    Smile,
    LipStretch,
    Pucker,
    BrowRaise,
    BrowFrown,
    BlinkRight,
    BlinkLeft,
    GazeYaw,
    GazePitch,
}

/// Number of channels.
pub const NUM_CHANNELS: usize = 16;

impl Key {
    fn get(&self, c: usize) -> Option<f32> {
        [
            self.roll,
            self.pitch,
            self.yaw,
            self.x_mm,
            self.y_mm,
            self.distance_mm,
            self.jaw_open,
            self.smile,
            self.lip_stretch,
            self.pucker,
            self.brow_raise,
            self.brow_frown,
            self.blink_right,
            self.blink_left,
            self.gaze_yaw,
            self.gaze_pitch,
        ][c]
    }
}

/// Which eye a blink closes.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Eye {
    /// Both eyes: a blink.
    #[default]
    Both,
    /// The subject's right eye: a wink.
    Right,
    /// The subject's left eye: a wink.
    Left,
}

/// A blink or wink starting at `t`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Blink {
    /// Start, seconds.
    pub t: f64,
    /// Which eye.
    #[serde(default)]
    pub eye: Eye,
    /// Whole duration, seconds (a natural blink takes 0.1–0.4 s).
    #[serde(default = "default_blink_s")]
    pub duration_s: f64,
}

fn default_blink_s() -> f64 {
    0.25
}

/// A side a hand comes in from.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
#[allow(missing_docs)]
pub enum Side {
    Left,
    #[default]
    Right,
    Below,
}

/// What is going on over an interval.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ConditionKind {
    /// The subject wears glasses: frames, and glare spots where the lenses mirror the
    /// LEDs, which can cover a pupil.
    Glasses {
        /// Radius of the glare spot on the lens, mm (the LED ring's mirror image plus
        /// the bloom of a saturated sensor).
        #[serde(default = "default_glare_mm")]
        glare_mm: f32,
    },
    /// A hand in front of the face, at `(x_mm, y_mm)` from the eye midpoint and
    /// `gap_mm` nearer the camera, sliding in from `enter` over `ramp_s`.
    Hand {
        /// Horizontal offset of the palm centre from the eye midpoint, mm.
        #[serde(default)]
        x_mm: f32,
        /// Vertical offset (down positive), mm.
        #[serde(default = "default_hand_y")]
        y_mm: f32,
        /// Distance in front of the eyes, mm.
        #[serde(default = "default_hand_gap")]
        gap_mm: f32,
        /// Side it comes in from.
        #[serde(default)]
        enter: Side,
        /// Seconds to slide in (and out).
        #[serde(default = "default_ramp")]
        ramp_s: f64,
    },
    /// The illuminator dimmed to `level` of its power (a weak supply, a far subject):
    /// the camera's automatic gain makes up half the loss in log terms (the image
    /// reaches `√level` of its brightness) and raises the noise by `1/√level`.
    LowLight {
        /// Fraction of the normal illumination.
        #[serde(default = "default_level")]
        level: f32,
    },
    /// Sensor noise of `sigma` grey levels (the default is 1.5).
    Noise {
        /// Standard deviation, grey levels.
        sigma: f32,
    },
}

fn default_glare_mm() -> f32 {
    3.5
}
fn default_hand_y() -> f32 {
    40.0
}
fn default_hand_gap() -> f32 {
    60.0
}
fn default_ramp() -> f64 {
    0.3
}
fn default_level() -> f32 {
    0.35
}

/// A condition over `[from, to)` seconds.
#[derive(Clone, Debug, Deserialize, PartialEq)]
pub struct Condition {
    /// Start, seconds.
    pub from: f64,
    /// End, seconds.
    pub to: f64,
    /// What happens.
    #[serde(flatten)]
    pub kind: ConditionKind,
}

/// A whole performance.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Script {
    /// A short name (the file stem when absent).
    #[serde(default)]
    pub name: String,
    /// Length, seconds.
    pub duration_s: f64,
    /// Frames per second (30 default).
    #[serde(default = "default_fps")]
    pub fps: f64,
    /// Frame width (640 default).
    #[serde(default = "default_width")]
    pub width: usize,
    /// Frame height (480 default; must be even, two fields).
    #[serde(default = "default_height")]
    pub height: usize,
    /// Seed of the sensor noise, drift and texture.
    #[serde(default)]
    pub seed: u64,
    /// The subject.
    #[serde(default)]
    pub subject: SubjectSpec,
    /// Keyframes, in any order.
    #[serde(default, rename = "key")]
    pub keys: Vec<Key>,
    /// Blinks and winks.
    #[serde(default, rename = "blink")]
    pub blinks: Vec<Blink>,
    /// Conditions.
    #[serde(default, rename = "condition")]
    pub conditions: Vec<Condition>,
}

fn default_fps() -> f64 {
    30.0
}
fn default_width() -> usize {
    640
}
fn default_height() -> usize {
    480
}

/// The state of the performance at one instant.
#[derive(Clone, Debug, PartialEq)]
pub struct State {
    /// Channel values, indexed by [`Channel`] as `usize`.
    pub channels: [f32; NUM_CHANNELS],
    /// Glasses glare radius in mm when glasses are worn.
    pub glasses: Option<f32>,
    /// A hand: palm centre offset from the eye midpoint `(x, y, -gap)` in mm, in
    /// camera axes, when a hand is up.
    pub hand: Option<[f32; 3]>,
    /// Illumination level (1 normal).
    pub light: f32,
    /// Sensor noise, grey levels.
    pub noise_sigma: f32,
}

impl State {
    /// One channel.
    pub fn get(&self, c: Channel) -> f32 {
        self.channels[c as usize]
    }
}

/// The sensor noise when no condition says otherwise, grey levels.
pub const DEFAULT_NOISE_SIGMA: f32 = 1.5;

fn ease(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

/// Closure of a blink `tau` seconds after it starts (0 open, 1 shut): a quick close, a
/// short hold and a slower opening, as lids move.
fn blink_closure(tau: f64, d: f64) -> f32 {
    if tau < 0.0 || tau > d {
        return 0.0;
    }
    let s = tau / d;
    let c = if s < 0.35 {
        ease(s / 0.35)
    } else if s < 0.5 {
        1.0
    } else {
        1.0 - ease((s - 0.5) / 0.5)
    };
    c as f32
}

impl Script {
    /// Parse and check a script.
    ///
    /// # Errors
    /// [`ScriptError::Parse`] for TOML that is not a script (the message names the
    /// line), [`ScriptError::Invalid`] for values out of range.
    pub fn parse(text: &str) -> Result<Script, ScriptError> {
        let mut s: Script = toml::from_str(text)?;
        s.keys.sort_by(|a, b| a.t.total_cmp(&b.t));
        s.validate()?;
        Ok(s)
    }

    /// The built-in default performance.
    pub fn default_performance() -> Script {
        // The default script is compiled in and tested; it always parses.
        Script::parse(DEFAULT_SCRIPT).unwrap_or_else(|e| unreachable!("built-in script: {e}"))
    }

    fn validate(&self) -> Result<(), ScriptError> {
        let bad = |m: String| Err(ScriptError::Invalid(m));
        if !(self.duration_s > 0.0 && self.duration_s <= 3600.0) {
            return bad(format!("duration_s {} must be in (0, 3600]", self.duration_s));
        }
        if !(self.fps >= 1.0 && self.fps <= 240.0) {
            return bad(format!("fps {} must be in [1, 240]", self.fps));
        }
        if self.width < 32
            || self.height < 32
            || self.width > 4096
            || self.height > 4096
            || self.height % 2 != 0
        {
            return bad(format!(
                "frame {}x{}: width and height must be in 32..=4096, height even",
                self.width, self.height
            ));
        }
        for k in &self.keys {
            if !k.t.is_finite() {
                return bad("a key has a non-finite time".into());
            }
            for c in 0..NUM_CHANNELS {
                if let Some(v) = k.get(c)
                    && !v.is_finite()
                {
                    return bad(format!("key at t = {}: non-finite value", k.t));
                }
            }
            if let Some(d) = k.distance_mm
                && !(200.0..=5000.0).contains(&d)
            {
                return bad(format!(
                    "key at t = {}: distance_mm {d} must be in 200..=5000",
                    k.t
                ));
            }
        }
        for c in &self.conditions {
            if !(c.from.is_finite() && c.to.is_finite() && c.from <= c.to) {
                return bad(format!("condition {:?}: needs from <= to", c.kind));
            }
            match c.kind {
                ConditionKind::LowLight { level } if !(0.01..=1.0).contains(&level) => {
                    return bad(format!("low_light level {level} must be in [0.01, 1]"));
                }
                ConditionKind::Noise { sigma } if !(0.0..=64.0).contains(&sigma) => {
                    return bad(format!("noise sigma {sigma} must be in [0, 64]"));
                }
                ConditionKind::Glasses { glare_mm } if !(0.0..=20.0).contains(&glare_mm) => {
                    return bad(format!("glasses glare_mm {glare_mm} must be in [0, 20]"));
                }
                ConditionKind::Hand { ramp_s, .. } if !(0.0..=10.0).contains(&ramp_s) => {
                    return bad(format!("hand ramp_s {ramp_s} must be in [0, 10]"));
                }
                _ => {}
            }
        }
        for b in &self.blinks {
            if !(b.t.is_finite() && b.duration_s > 0.0 && b.duration_s < 5.0) {
                return bad(format!("blink at {}: duration_s must be in (0, 5)", b.t));
            }
        }
        Ok(())
    }

    /// Number of frames in the performance.
    pub fn frame_count(&self) -> u64 {
        (self.duration_s * self.fps).floor() as u64
    }

    /// The state at `t` seconds.
    pub fn state_at(&self, t: f64) -> State {
        let mut channels = [0.0f32; NUM_CHANNELS];
        channels[Channel::DistanceMm as usize] = 600.0;
        for (c, out) in channels.iter_mut().enumerate() {
            let mut prev: Option<(f64, f32)> = None;
            for k in &self.keys {
                let Some(v) = k.get(c) else { continue };
                match prev {
                    None if k.t >= t => {
                        *out = v;
                        prev = None;
                        break;
                    }
                    Some((t0, v0)) if k.t >= t => {
                        let s = if k.t > t0 {
                            ease((t - t0) / (k.t - t0))
                        } else {
                            1.0
                        };
                        *out = v0 + (v - v0) * s as f32;
                        prev = None;
                        break;
                    }
                    _ => prev = Some((k.t, v)),
                }
            }
            if let Some((_, v)) = prev {
                *out = v;
            }
        }
        for b in &self.blinks {
            let c = blink_closure(t - b.t, b.duration_s);
            if c > 0.0 {
                if b.eye != Eye::Left {
                    let r = &mut channels[Channel::BlinkRight as usize];
                    *r = r.max(c);
                }
                if b.eye != Eye::Right {
                    let l = &mut channels[Channel::BlinkLeft as usize];
                    *l = l.max(c);
                }
            }
        }
        let mut state = State {
            channels,
            glasses: None,
            hand: None,
            light: 1.0,
            noise_sigma: DEFAULT_NOISE_SIGMA,
        };
        for c in &self.conditions {
            if t < c.from || t >= c.to {
                continue;
            }
            match c.kind {
                ConditionKind::Glasses { glare_mm } => state.glasses = Some(glare_mm),
                ConditionKind::LowLight { level } => state.light = state.light.min(level),
                ConditionKind::Noise { sigma } => state.noise_sigma = state.noise_sigma.max(sigma),
                ConditionKind::Hand {
                    x_mm,
                    y_mm,
                    gap_mm,
                    enter,
                    ramp_s,
                } => {
                    // Slide in from off-screen, hold, slide out.
                    let k = if ramp_s > 0.0 {
                        ease(((t - c.from) / ramp_s).min((c.to - t) / ramp_s))
                    } else {
                        1.0
                    } as f32;
                    let away = 400.0 * (1.0 - k);
                    let (dx, dy) = match enter {
                        Side::Left => (-away, 0.0),
                        Side::Right => (away, 0.0),
                        Side::Below => (0.0, away),
                    };
                    state.hand = Some([x_mm + dx, y_mm + dy, -gap_mm]);
                }
            }
        }
        state
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: &str = r#"
        duration_s = 4.0
        seed = 3
        [[key]]
        t = 1.0
        yaw = 0.0
        smile = 0.0
        [[key]]
        t = 3.0
        yaw = 30.0
        [[key]]
        t = 2.0
        smile = 1.0
        [[blink]]
        t = 2.0
        eye = "left"
        [[condition]]
        kind = "noise"
        from = 1.0
        to = 2.0
        sigma = 4.0
        [[condition]]
        kind = "hand"
        from = 2.0
        to = 3.0
    "#;

    #[test]
    fn channels_ease_between_their_own_keys() {
        let s = Script::parse(S).unwrap();
        let at = |t| s.state_at(t);
        assert_eq!(at(0.0).get(Channel::Yaw), 0.0);
        assert_eq!(at(2.0).get(Channel::Yaw), 15.0);
        assert_eq!(at(3.5).get(Channel::Yaw), 30.0);
        // Smile's keys are at 1 and 2 (the key at 3 does not pin it).
        assert_eq!(at(2.0).get(Channel::Smile), 1.0);
        assert_eq!(at(2.9).get(Channel::Smile), 1.0);
        assert!(at(1.5).get(Channel::Smile) == 0.5);
        // Ease: slow near the keys.
        assert!(at(1.1).get(Channel::Yaw) < 0.1 * 30.0 * 0.1 / 2.0 * 10.0);
        assert_eq!(at(0.0).get(Channel::DistanceMm), 600.0);
        assert_eq!(s.frame_count(), 120);
    }

    #[test]
    fn blinks_and_conditions_apply_in_their_interval() {
        let s = Script::parse(S).unwrap();
        let mid = s.state_at(2.0 + 0.25 * 0.4);
        assert_eq!(mid.get(Channel::BlinkLeft), 1.0);
        assert_eq!(mid.get(Channel::BlinkRight), 0.0);
        assert_eq!(s.state_at(1.5).noise_sigma, 4.0);
        assert_eq!(s.state_at(2.5).noise_sigma, DEFAULT_NOISE_SIGMA);
        assert!(s.state_at(2.5).hand.is_some());
        assert!(s.state_at(3.5).hand.is_none());
        // The hand starts off to the side and is in place mid-interval.
        assert!(s.state_at(2.01).hand.unwrap()[0] > 300.0);
        assert_eq!(s.state_at(2.5).hand.unwrap()[0], 0.0);
    }

    #[test]
    fn bad_scripts_say_why() {
        for (text, needle) in [
            ("duration_s = -1.0", "duration_s"),
            ("duration_s = 1.0\nheight = 481", "height"),
            ("duration_s = 1.0\n[[key]]\nt = 0.0\nyawn = 3.0", "yawn"),
            (
                "duration_s = 1.0\n[[key]]\nt = 0.0\ndistance_mm = 10.0",
                "distance_mm",
            ),
            (
                "duration_s = 1.0\n[[condition]]\nkind = \"rain\"\nfrom = 0.0\nto = 1.0",
                "rain",
            ),
            (
                "duration_s = 1.0\n[[condition]]\nkind = \"noise\"\nfrom = 2.0\nto = 1.0\nsigma = 3.0",
                "from",
            ),
            ("not toml at all [", "TOML"),
        ] {
            let e = Script::parse(text).unwrap_err().to_string();
            assert!(e.contains(needle) || needle == "TOML", "{text}: {e}");
        }
    }
}

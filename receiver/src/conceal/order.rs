//! The first line of concealment: datagrams put in order by sequence number and
//! calibration epoch, before any animation data is looked at (issue 5, item 5).
//!
//! Frames are played as soon as they arrive; there is no jitter buffer, because a
//! frame that is late by more than a frame interval is worth less to a live avatar
//! than the latency a buffer adds. So a frame older than the last one delivered is
//! dropped (counted `late` if it filled a gap, `duplicates` if it was delivered
//! before), and a gap in the sequence is counted `lost` and concealed downstream.
//!
//! Calibrations arrive on the reliable control stream, datagrams on the unreliable
//! one, so a frame can overtake the calibration it refers to. Such datagrams are held
//! (a bounded number) until their epoch's calibration comes, then delivered in
//! sequence order. Epochs are compared for equality only (the protocol's rule); the
//! order calibrations arrive in defines which one is current. A datagram of an older
//! epoch than the current one is stale and dropped.
//!
//! A datagram of 128 bytes (redundancy, `facecast_protocol::datagram`) carries the
//! previous frame's packet after the current one. That copy is used only when its
//! frame was never delivered and would still be in order: it is then delivered first,
//! counted `recovered` (and `delivered`; never `lost`), and the current frame after
//! it. A copy of a frame already delivered is dropped without being counted as a
//! duplicate (it is one by design); a copy of a frame already skipped counts `late`,
//! as the frame itself arriving late would.

use std::collections::VecDeque;

use facecast_protocol::codec::{self, DecodeError, Reference};
use facecast_protocol::datagram::FrameDatagram;
use facecast_protocol::{Calibration, Epoch, FrameParams};

/// How many datagrams of an unknown epoch are kept at most (3 s at 30 fps); beyond it
/// the oldest are dropped.
pub const MAX_HELD: usize = 90;

/// How many past calibrations are remembered, so that their late datagrams are
/// recognised as stale rather than held.
const MAX_CALIBRATIONS: usize = 8;

/// A frame this many sequence numbers behind the last one delivered (17 s at 30 fps)
/// means the sender restarted rather than that the frame is late.
pub const RESTART_BEHIND: u64 = 512;

/// How far back (in sequence numbers) gaps are remembered, to tell a late frame from a
/// duplicate.
const MISSING_WINDOW: u64 = 256;

/// Counters of what the orderer saw, for the receiver's stats.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OrderStats {
    /// Datagrams given to [`Orderer::push_datagram`].
    pub datagrams: u64,
    /// Frames delivered in order.
    pub delivered: u64,
    /// Sequence numbers skipped that never arrived later.
    pub lost: u64,
    /// Frames that arrived after a later frame had been delivered; not used.
    pub late: u64,
    /// Frames delivered or dropped before, arriving again.
    pub duplicates: u64,
    /// Datagrams that did not decode (wrong length, checksum, version, field range).
    pub malformed: u64,
    /// Datagrams of an epoch older than the current calibration.
    pub stale: u64,
    /// Datagrams held for a calibration and dropped because too many were waiting.
    pub held_dropped: u64,
    /// Datagrams that carried the previous frame's packet too (redundancy).
    pub redundant: u64,
    /// Frames delivered from such a copy because their own datagram never came
    /// (counted in `delivered` too).
    pub recovered: u64,
}

/// A frame delivered in order.
#[derive(Clone, Debug, PartialEq)]
pub struct Delivered {
    /// The decoded frame.
    pub params: FrameParams,
    /// This is the first frame of a new calibration epoch: the pipeline resets.
    pub new_epoch: bool,
    /// Frames lost between the previous delivered frame and this one.
    pub lost_before: u64,
}

/// Sequence and epoch ordering, sans-IO: datagrams and calibrations in, frames out.
#[derive(Debug)]
pub struct Orderer {
    /// Known calibrations, oldest first; the last is current.
    calibrations: VecDeque<Calibration>,
    /// Datagrams whose epoch has no calibration yet, in arrival order.
    held: VecDeque<FrameDatagram>,
    /// The last delivered frame, the reference for extending sequence numbers.
    last: Option<Reference>,
    /// The epoch of the last delivered frame.
    last_epoch: Option<Epoch>,
    /// Recent sequence numbers skipped over, ascending.
    missing: VecDeque<u64>,
    out: VecDeque<Delivered>,
    stats: OrderStats,
}

impl Default for Orderer {
    fn default() -> Self {
        Orderer::new()
    }
}

impl Orderer {
    /// An orderer that knows only the generic calibration (epoch 0).
    pub fn new() -> Orderer {
        Orderer {
            calibrations: VecDeque::from([Calibration::generic()]),
            held: VecDeque::new(),
            last: None,
            last_epoch: None,
            missing: VecDeque::new(),
            out: VecDeque::new(),
            stats: OrderStats::default(),
        }
    }

    /// The current calibration: the one that arrived last.
    pub fn calibration(&self) -> &Calibration {
        self.calibrations
            .back()
            .expect("the generic calibration is never removed")
    }

    /// What has been counted so far.
    pub fn stats(&self) -> OrderStats {
        self.stats
    }

    /// A new calibration epoch from the control stream. It becomes current; held
    /// datagrams of its epoch are delivered in sequence order. A calibration always
    /// starts the stream over (the next frame is the first of an epoch, whatever its
    /// sequence number), since a sender that recalibrates or restarts may reuse an
    /// epoch number.
    ///
    /// # Errors
    /// The calibration's own validation message when it is unusable; it is then
    /// ignored.
    pub fn push_calibration(&mut self, calib: Calibration) -> Result<(), &'static str> {
        calib.validate()?;
        self.calibrations.retain(|c| c.epoch != calib.epoch);
        self.calibrations.push_back(calib);
        self.last_epoch = None;
        while self.calibrations.len() > MAX_CALIBRATIONS {
            self.calibrations.pop_front();
        }
        let epoch = self.calibration().epoch;
        let (mine, others): (Vec<_>, Vec<_>) = self
            .held
            .drain(..)
            .partition(|d| codec::peek(d.current()).is_ok_and(|h| h.epoch == epoch));
        self.held = others.into();
        let reference = self.last.unwrap_or_default();
        // Each held frame with a flag: is it a redundant copy? Sorted by sequence, a
        // frame's own packet before copies of it, so a copy is used only for a frame
        // whose own datagram is missing.
        let mut frames: Vec<(FrameParams, bool)> = Vec::with_capacity(mine.len() * 2);
        for d in &mine {
            match codec::decode(d.current(), self.calibration(), reference) {
                Ok(p) => frames.push((p, false)),
                Err(_) => self.stats.malformed += 1,
            }
            if let Some(prev) = d.previous()
                && let Ok(p) = codec::decode(prev, self.calibration(), reference)
            {
                frames.push((p, true));
            }
        }
        frames.sort_by_key(|(p, copy)| (p.sequence, *copy));
        for (p, copy) in frames {
            if copy {
                self.accept_copy(p);
            } else {
                self.accept(p);
            }
        }
        Ok(())
    }

    /// One datagram from the network: 64 bytes, or 128 with the previous frame's
    /// packet (redundancy). Never fails: whatever is wrong is counted.
    pub fn push_datagram(&mut self, bytes: &[u8]) {
        self.stats.datagrams += 1;
        let Ok(datagram) = FrameDatagram::from_bytes(bytes) else {
            self.stats.malformed += 1;
            return;
        };
        let header = match datagram.check() {
            Ok((h, _)) => h,
            Err(_) => {
                self.stats.malformed += 1;
                return;
            }
        };
        self.stats.redundant += u64::from(datagram.is_redundant());
        let current = self.calibration().epoch;
        if header.epoch != current {
            if self.calibrations.iter().any(|c| c.epoch == header.epoch) {
                self.stats.stale += 1;
            } else {
                if self.held.len() == MAX_HELD {
                    self.held.pop_front();
                    self.stats.held_dropped += 1;
                }
                self.held.push_back(datagram);
            }
            return;
        }
        let reference = self.last.unwrap_or_default();
        // The older frame first, so that both are delivered in order. Both packets
        // passed their checksum; a copy that does not decode is the sender's bug and
        // is dropped with the datagram's current packet judged on its own.
        if let Some(prev) = datagram.previous()
            && let Ok(p) = codec::decode(prev, self.calibration(), reference)
        {
            self.accept_copy(p);
        }
        match codec::decode(
            datagram.current(),
            self.calibration(),
            self.last.unwrap_or_default(),
        ) {
            Ok(p) => self.accept(p),
            Err(DecodeError::EpochMismatch { .. }) => self.stats.stale += 1,
            Err(_) => self.stats.malformed += 1,
        }
    }

    /// Whether the copy `p` is of a frame never delivered: newer than the last frame
    /// delivered, or far behind it (the sender restarted). Unlike a frame's own packet,
    /// a copy does not start a new stream after a calibration: the frame it copies may
    /// have been delivered just before the calibration arrived (the control stream and
    /// the datagrams are not ordered with each other), and the sender's frame counter
    /// runs on across epochs.
    fn copy_is_new(&self, p: &FrameParams) -> bool {
        self.last
            .is_none_or(|l| p.sequence > l.sequence || p.sequence + RESTART_BEHIND < l.sequence)
    }

    /// The previous frame's packet from a redundant datagram.
    fn accept_copy(&mut self, p: FrameParams) {
        if self.copy_is_new(&p) {
            self.stats.recovered += 1;
            self.accept(p);
        } else if let Some(k) = self.missing.iter().position(|&s| s == p.sequence) {
            // Its frame was skipped as lost; the copy came too late to be shown.
            self.missing.remove(k);
            self.stats.late += 1;
            self.stats.lost -= 1;
        }
    }

    /// The next frame in order, if one is ready.
    pub fn poll_frame(&mut self) -> Option<Delivered> {
        self.out.pop_front()
    }

    fn accept(&mut self, p: FrameParams) {
        // A frame far behind the last one is not late: the sender restarted (its
        // frame counter began again). The stream starts over, as for a new epoch.
        let restarted = self
            .last
            .is_some_and(|l| p.sequence + RESTART_BEHIND < l.sequence);
        let new_epoch = self.last_epoch != Some(p.epoch) || restarted;
        let lost_before = match self.last {
            Some(last) if !new_epoch && p.sequence <= last.sequence => {
                if let Some(k) = self.missing.iter().position(|&s| s == p.sequence) {
                    self.missing.remove(k);
                    self.stats.late += 1;
                    self.stats.lost -= 1;
                } else {
                    self.stats.duplicates += 1;
                }
                return;
            }
            Some(last) if !new_epoch => {
                let gap = p.sequence - last.sequence - 1;
                let first = p.sequence.saturating_sub(MISSING_WINDOW).max(last.sequence + 1);
                self.missing.extend(first..p.sequence);
                gap
            }
            _ => {
                // A frame counted lost in a gap can still come as the first of a new
                // epoch (a calibration arrived between): it is shown after all, so it is
                // not lost.
                if let Some(k) = self.missing.iter().position(|&s| s == p.sequence) {
                    self.missing.remove(k);
                    self.stats.lost -= 1;
                }
                self.missing.clear();
                0
            }
        };
        while self
            .missing
            .front()
            .is_some_and(|&s| s + MISSING_WINDOW < p.sequence)
        {
            self.missing.pop_front();
        }
        self.stats.lost += lost_before;
        self.stats.delivered += 1;
        self.last = Some(Reference::of(&p));
        self.last_epoch = Some(p.epoch);
        self.out.push_back(Delivered {
            params: p,
            new_epoch,
            lost_before,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use facecast_protocol::{NUM_POINTS, PACKET_LEN, Pose, encode};

    fn calib(epoch: Epoch) -> Calibration {
        let mut c = Calibration::generic();
        c.epoch = epoch;
        c
    }

    pub(super) fn packet(calib: &Calibration, seq: u64) -> [u8; PACKET_LEN] {
        let mut p = FrameParams::no_face(seq, seq * 33_333, calib.epoch);
        p.face = true;
        p.pose = Pose::FRONTAL;
        p.translation = [320.0, 240.0];
        p.scale = 110.0 / calib.ipd;
        p.points = calib.project(p.pose, p.translation, p.scale);
        p.valid = [true; NUM_POINTS];
        encode(&p, calib)
    }

    fn drain(o: &mut Orderer) -> Vec<u64> {
        std::iter::from_fn(|| o.poll_frame())
            .map(|d| d.params.sequence)
            .collect()
    }

    #[test]
    fn in_order_frames_pass_and_gaps_count_as_lost() {
        let c = calib(0);
        let mut o = Orderer::new();
        for s in [0, 1, 2, 5, 6] {
            o.push_datagram(&packet(&c, s));
        }
        assert_eq!(drain(&mut o), vec![0, 1, 2, 5, 6]);
        assert_eq!(o.stats().lost, 2);
        assert_eq!(o.stats().delivered, 5);
    }

    #[test]
    fn duplicates_and_late_frames_are_dropped_and_told_apart() {
        let c = calib(0);
        let mut o = Orderer::new();
        for s in [0, 1, 3, 2, 3, 1, 4] {
            o.push_datagram(&packet(&c, s));
        }
        assert_eq!(drain(&mut o), vec![0, 1, 3, 4]);
        let st = o.stats();
        assert_eq!((st.late, st.duplicates, st.lost), (1, 2, 0));
    }

    #[test]
    fn datagrams_before_their_calibration_are_held_until_it_comes() {
        let c0 = calib(0);
        let c5 = calib(5);
        let mut o = Orderer::new();
        o.push_datagram(&packet(&c0, 10));
        for s in [13, 11, 12] {
            o.push_datagram(&packet(&c5, s));
        }
        let first: Vec<_> = std::iter::from_fn(|| o.poll_frame()).collect();
        assert_eq!(first.len(), 1);
        o.push_calibration(c5.clone()).unwrap();
        let next: Vec<_> = std::iter::from_fn(|| o.poll_frame()).collect();
        let seqs: Vec<_> = next.iter().map(|d| d.params.sequence).collect();
        assert_eq!(seqs, vec![11, 12, 13]);
        assert!(next[0].new_epoch && !next[1].new_epoch);
        // A late frame of the old epoch is stale now.
        o.push_datagram(&packet(&c0, 9));
        assert_eq!(o.stats().stale, 1);
        assert!(o.poll_frame().is_none());
    }

    #[test]
    fn garbage_is_counted_not_fatal() {
        let c = calib(0);
        let mut o = Orderer::new();
        o.push_datagram(&[1, 2, 3]);
        let mut bad = packet(&c, 4);
        bad[20] ^= 0x40;
        o.push_datagram(&bad);
        o.push_datagram(&packet(&c, 5));
        assert_eq!(drain(&mut o), vec![5]);
        assert_eq!(o.stats().malformed, 2);
        let mut broken = calib(3);
        broken.ipd = -1.0;
        assert!(o.push_calibration(broken).is_err());
        assert_eq!(o.calibration().epoch, 0);
    }

    #[test]
    fn holding_is_bounded() {
        let c7 = calib(7);
        let mut o = Orderer::new();
        for s in 0..(MAX_HELD as u64 + 10) {
            o.push_datagram(&packet(&c7, s));
        }
        assert_eq!(o.stats().held_dropped, 10);
        o.push_calibration(c7).unwrap();
        let seqs = drain(&mut o);
        assert_eq!(seqs.len(), MAX_HELD);
        assert_eq!(seqs[0], 10);
    }

    #[test]
    fn a_restarted_sender_is_followed_not_dropped_as_late() {
        let c = calib(0);
        let mut o = Orderer::new();
        for s in 5000..5010 {
            o.push_datagram(&packet(&c, s));
        }
        for s in 0..3 {
            o.push_datagram(&packet(&c, s));
        }
        let d: Vec<_> = std::iter::from_fn(|| o.poll_frame()).collect();
        assert_eq!(d.len(), 13);
        assert!(
            d[10].new_epoch && d[10].params.sequence == 0,
            "{:?}",
            d[10].params.sequence
        );
        // A recalibration with the same epoch number starts over too.
        o.push_calibration(calib(0)).unwrap();
        o.push_datagram(&packet(&c, 1));
        let d = o.poll_frame().unwrap();
        assert!(d.new_epoch && d.params.sequence == 1);
    }

    fn pair(calib: &Calibration, seq: u64) -> Vec<u8> {
        FrameDatagram::pair(&packet(calib, seq), &packet(calib, seq - 1))
            .as_bytes()
            .to_vec()
    }

    #[test]
    fn redundancy_recovers_single_losses_in_order_and_counts_once() {
        let c = calib(0);
        let mut o = Orderer::new();
        o.push_datagram(&packet(&c, 0));
        // Datagrams 3, 7 and 8 lost: 3 and 8 come back with the next datagram, 7 is
        // gone with 8.
        for s in (1..20).filter(|s| ![3, 7, 8].contains(s)) {
            o.push_datagram(&pair(&c, s));
        }
        let want: Vec<u64> = (0..20).filter(|&s| s != 7).collect();
        assert_eq!(drain(&mut o), want);
        let st = o.stats();
        assert_eq!((st.delivered, st.recovered, st.lost), (19, 2, 1));
        assert_eq!((st.duplicates, st.late, st.malformed), (0, 0, 0));
        assert_eq!(st.delivered + st.lost, 20);
        assert_eq!(st.redundant, 16);
    }

    #[test]
    fn without_loss_the_copies_are_never_counted() {
        let c = calib(0);
        let mut o = Orderer::new();
        o.push_datagram(&packet(&c, 0));
        for s in 1..50 {
            o.push_datagram(&pair(&c, s));
        }
        assert_eq!(drain(&mut o), (0..50).collect::<Vec<_>>());
        let st = o.stats();
        assert_eq!(
            (st.delivered, st.recovered, st.lost, st.duplicates, st.late),
            (50, 0, 0, 0, 0)
        );
    }

    #[test]
    fn a_reordered_frame_is_recovered_once_and_its_own_datagram_is_a_duplicate() {
        let c = calib(0);
        let mut o = Orderer::new();
        for s in [0, 1] {
            o.push_datagram(&packet(&c, s));
        }
        // 3 (carrying 2) overtakes 2; then 2 and a late 1-carrying copy come.
        o.push_datagram(&pair(&c, 3));
        o.push_datagram(&pair(&c, 2));
        o.push_datagram(&pair(&c, 4));
        assert_eq!(drain(&mut o), vec![0, 1, 2, 3, 4]);
        let st = o.stats();
        assert_eq!(
            (st.delivered, st.recovered, st.lost, st.duplicates, st.late),
            (5, 1, 0, 1, 0)
        );
        // 5 and 6 are skipped (8 carries 7), then 6 comes with a copy of 5: both late,
        // no longer lost.
        o.push_datagram(&pair(&c, 8));
        assert_eq!((o.stats().lost, o.stats().recovered), (2, 2));
        o.push_datagram(&pair(&c, 6));
        let st = o.stats();
        assert_eq!((st.lost, st.late, st.recovered), (0, 2, 2), "{st:?}");
        assert_eq!(drain(&mut o), vec![7, 8]);
    }

    #[test]
    fn held_redundant_datagrams_release_each_frame_once() {
        let c5 = calib(5);
        let mut o = Orderer::new();
        for s in [13, 11] {
            o.push_datagram(&pair(&c5, s));
        }
        o.push_calibration(c5).unwrap();
        assert_eq!(drain(&mut o), vec![10, 11, 12, 13]);
        let st = o.stats();
        assert_eq!((st.delivered, st.recovered, st.duplicates, st.lost), (4, 2, 0, 0));
    }

    #[test]
    fn a_redundant_datagram_that_does_not_pair_up_is_malformed() {
        let c = calib(0);
        let mut o = Orderer::new();
        let mut d = packet(&c, 5).to_vec();
        d.extend_from_slice(&packet(&c, 3));
        o.push_datagram(&d);
        let mut d = pair(&c, 6);
        d[100] ^= 0x10;
        o.push_datagram(&d);
        o.push_datagram(&pair(&c, 6)[..100]);
        o.push_datagram(&[pair(&c, 6), vec![0]].concat());
        assert_eq!(drain(&mut o), Vec::<u64>::new());
        assert_eq!(o.stats().malformed, 4);
    }

    #[test]
    fn a_calibration_between_a_frame_and_its_copy_does_not_deliver_it_twice() {
        let c = calib(0);
        let mut o = Orderer::new();
        o.push_datagram(&packet(&c, 0));
        o.push_datagram(&pair(&c, 1));
        // The epoch's calibration overtaken by the datagrams: the stream starts over,
        // but frame 1 was delivered already.
        o.push_calibration(calib(0)).unwrap();
        o.push_datagram(&pair(&c, 2));
        o.push_datagram(&pair(&c, 4));
        assert_eq!(drain(&mut o), vec![0, 1, 2, 3, 4]);
        let st = o.stats();
        assert_eq!((st.delivered, st.recovered, st.lost, st.duplicates), (5, 1, 0, 0));
    }
}

#[cfg(test)]
mod accounting {
    use super::tests::packet;
    use super::*;

    /// A frame counted lost, then delivered as the first frame after a calibration
    /// (the sender switched epochs between), is not lost.
    #[test]
    fn a_gap_filled_after_a_calibration_is_not_lost() {
        let c = Calibration::generic();
        let mut o = Orderer::new();
        o.push_datagram(&packet(&c, 100));
        o.push_datagram(&packet(&c, 102));
        assert_eq!(o.stats().lost, 1);
        o.push_calibration(c.clone()).unwrap();
        o.push_datagram(&packet(&c, 101));
        let st = o.stats();
        assert_eq!((st.delivered, st.lost, st.late), (3, 0, 0));
    }

    /// Frames jittered by up to three frame intervals and a quarter lost: every
    /// sequence number is delivered, counted lost, or counted late, once.
    #[test]
    fn delivered_lost_and_late_never_count_a_frame_twice() {
        let c = Calibration::generic();
        for seed in 0..200u64 {
            let mut x = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
            let mut rnd = || {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                x
            };
            const N: u64 = 300;
            let mut arrivals: Vec<(u64, u64)> = (0..N)
                .filter_map(|s| {
                    let lost = rnd() % 4 == 0;
                    let at = s * 33 + rnd() % 100;
                    (!lost).then_some((at, s))
                })
                .collect();
            arrivals.sort();
            let mut o = Orderer::new();
            for &(_, s) in &arrivals {
                o.push_datagram(&packet(&c, s));
            }
            let st = o.stats();
            let first = arrivals.iter().map(|a| a.1).min().unwrap();
            let last = arrivals.iter().map(|a| a.1).max().unwrap();
            assert!(
                st.delivered + st.lost + st.late <= last - first + 1,
                "seed {seed}: {st:?} over {first}..={last}"
            );
        }
    }
}

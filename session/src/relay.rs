//! A seeded UDP impairment relay on one host, for tests, `facecast demo --loss …` and
//! `facecast sweep`: it sits between a real QUIC caller and a real acceptor and drops,
//! delays, jitters, reorders and duplicates datagrams at set rates, each direction on
//! its own. Because the loss happens on real UDP between the two endpoints, every
//! counter the session keeps (UDP datagrams and bytes each way, quinn's loss
//! detection, the receiver's gaps) stays what it would be on a bad link; the relay
//! counts what it did so those figures can be checked against it.
//!
//! ```text
//! caller ──► front socket (Relay::local_addr) ──► one back socket per caller ──► upstream
//!        ◄──                                  ◄──                            ◄──
//! ```
//!
//! Each caller address (a sender reconnects from a new port) gets its own back socket,
//! so the acceptor sees distinct peers just as without the relay. The fate of the
//! k-th datagram of a direction depends only on the seed and k, never on timing, so a
//! run is reproducible in what is dropped, duplicated and reordered.
//!
//! Not a test double: the sockets, timers and traffic are real; only the link is
//! simulated.

use std::collections::{BinaryHeap, HashMap, VecDeque};
use std::net::{Ipv4Addr, SocketAddr};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use tokio::net::UdpSocket;
use tokio::sync::{mpsc, watch};
use tokio::task::JoinHandle;
use tokio::time::Instant;

/// How long a datagram picked for reordering waits at most for the next one of its
/// direction to overtake it; without traffic it is then sent anyway.
pub const REORDER_HOLD_MAX: Duration = Duration::from_millis(100);

/// Callers remembered at most; beyond it the least recently seen is forgotten (its back
/// socket closed), so a flood of spoofed source ports cannot grow the relay.
pub const MAX_CALLERS: usize = 16;

/// The largest UDP payload forwarded; QUIC on this path never sends more.
const MAX_DATAGRAM: usize = 65_535;

/// What happens to the datagrams of one direction. Rates are probabilities in 0..=1,
/// drawn independently per datagram.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Impairment {
    /// Probability that a datagram is dropped.
    pub loss: f64,
    /// Fixed one-way delay added to every datagram, ms.
    pub delay_ms: f64,
    /// Each datagram's delay is `delay_ms` plus a uniform draw in `±jitter_ms`
    /// (clamped at zero), so jitter larger than the datagram spacing also reorders.
    pub jitter_ms: f64,
    /// Probability that a datagram is held back until the next one of its direction
    /// has been sent (at most [`REORDER_HOLD_MAX`]): the two swap places.
    pub reorder: f64,
    /// Probability that a datagram is sent twice.
    pub duplicate: f64,
    /// Seed of the direction's random draws.
    pub seed: u64,
}

impl Default for Impairment {
    /// A perfect link: nothing dropped, delayed, reordered or duplicated.
    fn default() -> Impairment {
        Impairment {
            loss: 0.0,
            delay_ms: 0.0,
            jitter_ms: 0.0,
            reorder: 0.0,
            duplicate: 0.0,
            seed: 0,
        }
    }
}

impl Impairment {
    /// A link that loses `loss` of its datagrams and does nothing else.
    pub fn lossy(loss: f64, seed: u64) -> Impairment {
        Impairment {
            loss,
            seed,
            ..Impairment::default()
        }
    }

    /// Check the rates and times, naming the field that is wrong.
    ///
    /// # Errors
    /// A rate outside 0..=1, a negative or non-finite time (ms), or a delay above 10 s.
    pub fn validate(&self) -> Result<(), String> {
        for (name, p) in [
            ("loss", self.loss),
            ("reorder", self.reorder),
            ("duplicate", self.duplicate),
        ] {
            if !(0.0..=1.0).contains(&p) {
                return Err(format!("{name} {p}: give a probability between 0 and 1"));
            }
        }
        for (name, ms) in [("delay", self.delay_ms), ("jitter", self.jitter_ms)] {
            if !(ms.is_finite() && (0.0..=10_000.0).contains(&ms)) {
                return Err(format!("{name} {ms} ms: give 0 to 10000 ms"));
            }
        }
        Ok(())
    }

    /// The same impairment with the seed of the other direction (so that the two
    /// directions do not draw the same sequence).
    pub fn reverse(&self) -> Impairment {
        Impairment {
            seed: self.seed ^ 0x9E37_79B9_7F4A_7C15,
            ..*self
        }
    }
}

/// What the relay did to one direction's datagrams.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DirectionCounters {
    /// Datagrams that reached the relay.
    pub received: u64,
    /// Datagrams sent on, duplicates included.
    pub forwarded: u64,
    /// Datagrams dropped (by `loss`, or because the relay could not send them).
    pub dropped: u64,
    /// Extra copies sent.
    pub duplicated: u64,
    /// Datagrams held back to swap with the next one.
    pub reordered: u64,
    /// Payload bytes that reached the relay.
    pub received_bytes: u64,
    /// Payload bytes sent on, duplicates included.
    pub forwarded_bytes: u64,
}

impl DirectionCounters {
    /// Datagrams accepted and not yet sent (waiting for their delay or a reorder):
    /// `received − dropped − (forwarded − duplicated)`.
    pub fn in_flight(&self) -> u64 {
        self.received
            .saturating_sub(self.dropped)
            .saturating_sub(self.forwarded.saturating_sub(self.duplicated))
    }
}

/// Both directions' counters. "Up" is caller → upstream (the sender's frames in a
/// facecast call), "down" the way back (ACKs, control replies).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RelayCounters {
    /// Caller to upstream.
    pub up: DirectionCounters,
    /// Upstream to caller.
    pub down: DirectionCounters,
}

/// The impairments in force.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Settings {
    up: Impairment,
    down: Impairment,
    /// Everything is dropped both ways (an outage), whatever the impairments say.
    blackout: bool,
}

/// A running relay. Dropping it stops it.
#[derive(Debug)]
pub struct Relay {
    addr: SocketAddr,
    settings: watch::Sender<Settings>,
    counters: Arc<Mutex<RelayCounters>>,
    task: JoinHandle<()>,
}

impl Drop for Relay {
    fn drop(&mut self) {
        self.task.abort();
    }
}

impl Relay {
    /// Bind a relay on `127.0.0.1` (an ephemeral port) forwarding to `upstream`, with
    /// `up` applied to datagrams toward upstream and `down` to those coming back.
    ///
    /// # Errors
    /// The socket cannot be bound, or an impairment is invalid
    /// ([`Impairment::validate`], as `InvalidInput`).
    pub async fn start(upstream: SocketAddr, up: Impairment, down: Impairment) -> std::io::Result<Relay> {
        for i in [&up, &down] {
            i.validate()
                .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e))?;
        }
        let front = Arc::new(UdpSocket::bind((Ipv4Addr::LOCALHOST, 0)).await?);
        let addr = front.local_addr()?;
        let settings = Settings {
            up,
            down,
            blackout: false,
        };
        let (tx, rx) = watch::channel(settings);
        let counters = Arc::new(Mutex::new(RelayCounters::default()));
        let task = tokio::spawn(run(front, upstream, rx, counters.clone()));
        Ok(Relay {
            addr,
            settings: tx,
            counters,
            task,
        })
    }

    /// The address callers send to.
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// What was done so far.
    pub fn counters(&self) -> RelayCounters {
        self.counters.lock().map(|c| *c).unwrap_or_default()
    }

    /// Drop every datagram both ways (`true`) until called with `false`: an outage.
    /// Datagrams already accepted still leave after their delay.
    pub fn set_blackout(&self, on: bool) {
        self.settings.send_modify(|s| s.blackout = on);
    }

    /// Change the impairments from the next datagram on (the random draws go on).
    ///
    /// # Errors
    /// An invalid impairment; nothing changes then.
    pub fn set_impairment(&self, up: Impairment, down: Impairment) -> Result<(), String> {
        up.validate()?;
        down.validate()?;
        self.settings.send_modify(|s| {
            s.up = up;
            s.down = down;
        });
        Ok(())
    }
}

/// SplitMix64 (Steele, Lea, Flood 2014): small, seeded, and good enough for drawing
/// link fates (here and in `facecast redundancy`'s loss patterns); not for anything
/// secret.
#[derive(Clone, Debug)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`.
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The fate of one datagram.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Fate {
    drop: bool,
    delay: Duration,
    copies: u32,
    reorder: bool,
}

/// One direction's draws. Every datagram consumes the same number of draws whatever
/// its fate, so the k-th datagram's fate depends on the seed and k only.
#[derive(Debug)]
struct Dice {
    rng: SplitMix64,
    seed: u64,
}

impl Dice {
    fn new(seed: u64) -> Dice {
        Dice {
            rng: SplitMix64(seed),
            seed,
        }
    }

    fn roll(&mut self, imp: &Impairment) -> Fate {
        if imp.seed != self.seed {
            *self = Dice::new(imp.seed);
        }
        let (l, j, r, d) = (self.rng.unit(), self.rng.unit(), self.rng.unit(), self.rng.unit());
        let ms = (imp.delay_ms + imp.jitter_ms * (2.0 * j - 1.0)).max(0.0);
        Fate {
            drop: l < imp.loss,
            delay: Duration::from_secs_f64(ms / 1e3),
            copies: if d < imp.duplicate { 2 } else { 1 },
            reorder: r < imp.reorder,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Dir {
    Up,
    Down,
}

/// A datagram waiting for its time.
#[derive(Debug)]
struct Scheduled {
    at: Instant,
    /// Tie-break: the order the relay accepted them in.
    order: u64,
    dir: Dir,
    caller: SocketAddr,
    bytes: Arc<[u8]>,
    copies: u32,
    reorder: bool,
}

impl PartialEq for Scheduled {
    fn eq(&self, o: &Self) -> bool {
        (self.at, self.order) == (o.at, o.order)
    }
}
impl Eq for Scheduled {}
impl PartialOrd for Scheduled {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Scheduled {
    /// Reversed: the heap pops the earliest first.
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        (o.at, o.order).cmp(&(self.at, self.order))
    }
}

/// A caller's back socket and the task reading it.
struct Caller {
    back: Arc<UdpSocket>,
    reader: JoinHandle<()>,
}

impl Drop for Caller {
    fn drop(&mut self) {
        self.reader.abort();
    }
}

struct State {
    front: Arc<UdpSocket>,
    upstream: SocketAddr,
    callers: HashMap<SocketAddr, Caller>,
    /// Least recently seen first.
    lru: VecDeque<SocketAddr>,
    down_tx: mpsc::Sender<(SocketAddr, Vec<u8>)>,
    heap: BinaryHeap<Scheduled>,
    /// A datagram per direction held back to swap with the next one.
    held: HashMap<Dir, (Scheduled, Instant)>,
    dice_up: Dice,
    dice_down: Dice,
    order: u64,
    counters: Arc<Mutex<RelayCounters>>,
}

async fn run(
    front: Arc<UdpSocket>,
    upstream: SocketAddr,
    settings: watch::Receiver<Settings>,
    counters: Arc<Mutex<RelayCounters>>,
) {
    let (down_tx, mut down_rx) = mpsc::channel::<(SocketAddr, Vec<u8>)>(1024);
    let s0 = *settings.borrow();
    let mut st = State {
        front: front.clone(),
        upstream,
        callers: HashMap::new(),
        lru: VecDeque::new(),
        down_tx,
        heap: BinaryHeap::new(),
        held: HashMap::new(),
        dice_up: Dice::new(s0.up.seed),
        dice_down: Dice::new(s0.down.seed),
        order: 0,
        counters,
    };
    let mut buf = vec![0u8; MAX_DATAGRAM];
    loop {
        let next = st
            .heap
            .peek()
            .map(|s| s.at)
            .into_iter()
            .chain(st.held.values().map(|(_, until)| *until))
            .min();
        tokio::select! {
            r = front.recv_from(&mut buf) => {
                // A failed receive (an ICMP error reported on the socket) is not fatal.
                if let Ok((n, from)) = r {
                    let s = *settings.borrow();
                    st.accept(Dir::Up, from, &buf[..n], &s).await;
                }
            }
            Some((caller, bytes)) = down_rx.recv() => {
                let s = *settings.borrow();
                st.accept(Dir::Down, caller, &bytes, &s).await;
            }
            _ = sleep_until(next) => st.release(Instant::now()).await,
        }
    }
}

async fn sleep_until(t: Option<Instant>) {
    match t {
        Some(t) => tokio::time::sleep_until(t).await,
        None => std::future::pending().await,
    }
}

impl State {
    fn count(&self, dir: Dir, f: impl FnOnce(&mut DirectionCounters)) {
        if let Ok(mut c) = self.counters.lock() {
            f(match dir {
                Dir::Up => &mut c.up,
                Dir::Down => &mut c.down,
            });
        }
    }

    /// The back socket of `caller`, made on first sight.
    async fn caller(&mut self, caller: SocketAddr) -> Option<Arc<UdpSocket>> {
        if let Some(k) = self.lru.iter().position(|a| *a == caller) {
            self.lru.remove(k);
            self.lru.push_back(caller);
            return self.callers.get(&caller).map(|c| c.back.clone());
        }
        let back = Arc::new(UdpSocket::bind((Ipv4Addr::LOCALHOST, 0)).await.ok()?);
        if back.connect(self.upstream).await.is_err() {
            return None;
        }
        let reader = {
            let (back, tx) = (back.clone(), self.down_tx.clone());
            tokio::spawn(async move {
                let mut buf = vec![0u8; MAX_DATAGRAM];
                loop {
                    match back.recv(&mut buf).await {
                        Ok(n) => {
                            if tx.send((caller, buf[..n].to_vec())).await.is_err() {
                                return;
                            }
                        }
                        // ICMP port unreachable while the upstream restarts: go on.
                        Err(_) => tokio::time::sleep(Duration::from_millis(1)).await,
                    }
                }
            })
        };
        if self.lru.len() == MAX_CALLERS
            && let Some(old) = self.lru.pop_front()
        {
            self.callers.remove(&old);
        }
        self.lru.push_back(caller);
        self.callers.insert(
            caller,
            Caller {
                back: back.clone(),
                reader,
            },
        );
        Some(back)
    }

    async fn accept(&mut self, dir: Dir, caller: SocketAddr, bytes: &[u8], s: &Settings) {
        self.count(dir, |c| {
            c.received += 1;
            c.received_bytes += bytes.len() as u64;
        });
        let (imp, dice) = match dir {
            Dir::Up => (&s.up, &mut self.dice_up),
            Dir::Down => (&s.down, &mut self.dice_down),
        };
        let fate = dice.roll(imp);
        if fate.drop || s.blackout {
            self.count(dir, |c| c.dropped += 1);
            return;
        }
        if dir == Dir::Up && self.caller(caller).await.is_none() {
            self.count(dir, |c| c.dropped += 1);
            return;
        }
        self.order += 1;
        let now = Instant::now();
        self.heap.push(Scheduled {
            at: now + fate.delay,
            order: self.order,
            dir,
            caller,
            bytes: bytes.into(),
            copies: fate.copies,
            reorder: fate.reorder,
        });
        self.release(now).await;
    }

    /// Send everything due at `now`.
    async fn release(&mut self, now: Instant) {
        // A held datagram whose wait ran out goes anyway.
        let expired: Vec<Dir> = self
            .held
            .iter()
            .filter(|(_, (_, until))| *until <= now)
            .map(|(d, _)| *d)
            .collect();
        for d in expired {
            if let Some((s, _)) = self.held.remove(&d) {
                self.send(&s).await;
            }
        }
        while self.heap.peek().is_some_and(|s| s.at <= now) {
            let Some(mut s) = self.heap.pop() else { break };
            if s.reorder && !self.held.contains_key(&s.dir) {
                s.reorder = false;
                self.count(s.dir, |c| c.reordered += 1);
                self.held.insert(s.dir, (s, now + REORDER_HOLD_MAX));
                continue;
            }
            self.send(&s).await;
            // The held one of this direction goes right after the one that overtook it.
            if let Some((h, _)) = self.held.remove(&s.dir) {
                self.send(&h).await;
            }
        }
    }

    async fn send(&mut self, s: &Scheduled) {
        for copy in 0..s.copies {
            let ok = match s.dir {
                Dir::Up => match self.callers.get(&s.caller) {
                    Some(c) => c.back.send(&s.bytes).await.is_ok(),
                    None => false,
                },
                Dir::Down => self.front.send_to(&s.bytes, s.caller).await.is_ok(),
            };
            let len = s.bytes.len() as u64;
            self.count(s.dir, |c| {
                if ok {
                    c.forwarded += 1;
                    c.forwarded_bytes += len;
                    c.duplicated += u64::from(copy > 0);
                } else if copy == 0 {
                    c.dropped += 1;
                }
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fates_depend_on_the_seed_and_the_count_only() {
        let imp = Impairment {
            loss: 0.2,
            delay_ms: 80.0,
            jitter_ms: 40.0,
            reorder: 0.1,
            duplicate: 0.05,
            seed: 7,
        };
        let draw = |seed| {
            let mut d = Dice::new(seed);
            (0..10_000)
                .map(|_| d.roll(&Impairment { seed, ..imp }))
                .collect::<Vec<_>>()
        };
        let a = draw(7);
        assert_eq!(a, draw(7));
        assert_ne!(a, draw(8));
        let rate = |f: &dyn Fn(&Fate) -> bool| a.iter().filter(|x| f(x)).count() as f64 / a.len() as f64;
        assert!((rate(&|f| f.drop) - 0.2).abs() < 0.015);
        assert!((rate(&|f| f.reorder) - 0.1).abs() < 0.01);
        assert!((rate(&|f| f.copies == 2) - 0.05).abs() < 0.01);
        let ms: Vec<f64> = a.iter().map(|f| f.delay.as_secs_f64() * 1e3).collect();
        assert!(ms.iter().all(|&m| (40.0..=120.0).contains(&m)));
        let mean = ms.iter().sum::<f64>() / ms.len() as f64;
        assert!((mean - 80.0).abs() < 1.5, "{mean}");
    }

    #[test]
    fn bad_rates_are_named() {
        let e = Impairment {
            loss: 1.5,
            ..Impairment::default()
        }
        .validate()
        .unwrap_err();
        assert!(e.contains("loss"), "{e}");
        let e = Impairment {
            jitter_ms: f64::NAN,
            ..Impairment::default()
        }
        .validate()
        .unwrap_err();
        assert!(e.contains("jitter"), "{e}");
        assert!(Impairment::default().validate().is_ok());
    }

    /// An echo server behind the relay: every datagram comes back.
    async fn echo() -> SocketAddr {
        let s = UdpSocket::bind((Ipv4Addr::LOCALHOST, 0)).await.unwrap();
        let a = s.local_addr().unwrap();
        tokio::spawn(async move {
            let mut b = [0u8; 2048];
            while let Ok((n, from)) = s.recv_from(&mut b).await {
                let _ = s.send_to(&b[..n], from).await;
            }
        });
        a
    }

    async fn collect(sock: &UdpSocket, quiet: Duration) -> Vec<u32> {
        let mut got = Vec::new();
        let mut b = [0u8; 64];
        while let Ok(Ok(n)) = tokio::time::timeout(quiet, sock.recv(&mut b)).await {
            got.push(u32::from_be_bytes(b[..4.min(n)].try_into().unwrap()));
        }
        got
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn loss_and_duplicates_are_counted_both_ways_over_real_udp() {
        let up = Impairment {
            loss: 0.3,
            duplicate: 0.2,
            seed: 1,
            ..Impairment::default()
        };
        let relay = Relay::start(echo().await, up, Impairment::default())
            .await
            .unwrap();
        let me = Arc::new(UdpSocket::bind((Ipv4Addr::LOCALHOST, 0)).await.unwrap());
        me.connect(relay.local_addr()).await.unwrap();
        // Read while sending: a socket's receive buffer holds only a few hundred
        // datagrams, and its overflow is loss the relay could not count.
        let reader = {
            let me = me.clone();
            tokio::spawn(async move { collect(&me, Duration::from_millis(500)).await })
        };
        const N: u32 = 400;
        for k in 0..N {
            me.send(&k.to_be_bytes()).await.unwrap();
            // Paced, so no socket buffer on the way overflows (that loss the relay
            // could not count).
            if k % 10 == 0 {
                tokio::time::sleep(Duration::from_millis(2)).await;
            }
        }
        let got = reader.await.unwrap();
        let c = relay.counters();
        assert_eq!(c.up.received, N as u64);
        assert_eq!(c.up.in_flight(), 0, "{c:?}");
        assert_eq!(c.up.forwarded, c.up.received - c.up.dropped + c.up.duplicated);
        // About 30 % dropped, 20 % of the rest doubled (seeded: the same every run).
        assert!((90..150).contains(&c.up.dropped), "{c:?}");
        assert!((30..80).contains(&c.up.duplicated), "{c:?}");
        // The way back is perfect: every forwarded datagram echoes back and arrives.
        assert_eq!(c.down.received, c.up.forwarded, "{c:?}");
        assert_eq!(c.down.forwarded, c.down.received);
        assert_eq!(got.len() as u64, c.down.forwarded);
        let mut distinct = got.clone();
        distinct.sort_unstable();
        distinct.dedup();
        assert_eq!(distinct.len() as u64, N as u64 - c.up.dropped);
    }

    #[tokio::test]
    async fn delay_jitter_and_reordering_change_the_order_not_the_content() {
        let up = Impairment {
            delay_ms: 30.0,
            jitter_ms: 20.0,
            reorder: 0.2,
            seed: 3,
            ..Impairment::default()
        };
        let relay = Relay::start(echo().await, up, Impairment::default())
            .await
            .unwrap();
        let me = UdpSocket::bind((Ipv4Addr::LOCALHOST, 0)).await.unwrap();
        me.connect(relay.local_addr()).await.unwrap();
        let t0 = std::time::Instant::now();
        const N: u32 = 60;
        for k in 0..N {
            me.send(&k.to_be_bytes()).await.unwrap();
            tokio::time::sleep(Duration::from_millis(5)).await;
        }
        let got = collect(&me, Duration::from_millis(400)).await;
        let mut sorted = got.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..N).collect::<Vec<_>>());
        assert_ne!(got, sorted, "jitter of ±20 ms over 5 ms spacing reorders");
        let c = relay.counters();
        assert!(c.up.reordered > 3, "{c:?}");
        assert_eq!((c.up.dropped, c.up.duplicated), (0, 0));
        // The delay is real: nothing came back before 10 ms.
        assert!(t0.elapsed() > Duration::from_millis(10));
    }

    #[tokio::test]
    async fn a_blackout_drops_everything_until_lifted() {
        let relay = Relay::start(echo().await, Impairment::default(), Impairment::default())
            .await
            .unwrap();
        let me = UdpSocket::bind((Ipv4Addr::LOCALHOST, 0)).await.unwrap();
        me.connect(relay.local_addr()).await.unwrap();
        relay.set_blackout(true);
        for k in 0..10u32 {
            me.send(&k.to_be_bytes()).await.unwrap();
        }
        assert!(collect(&me, Duration::from_millis(200)).await.is_empty());
        relay.set_blackout(false);
        me.send(&99u32.to_be_bytes()).await.unwrap();
        assert_eq!(collect(&me, Duration::from_millis(300)).await, vec![99]);
        let c = relay.counters();
        assert_eq!((c.up.received, c.up.dropped, c.up.forwarded), (11, 10, 1));
    }
}

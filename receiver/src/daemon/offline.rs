//! `facecast-receiver render`: a packet file and its calibration file to PNG frames or
//! a Y4M, through the same pipeline as a live call, on the packets' own clock. Exactly
//! one picture per packet that carries a readable header.

use std::collections::HashMap;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use crate::Pipeline;
use crate::conceal::ConcealConfig;
use crate::render::{ColorY4mWriter, Headless, load_avatar};
use anyhow::{Context, bail};
use facecast_protocol::calibration_file::read_calibrations;
use facecast_protocol::codec::{extend, packets, peek};

/// What `render` was asked to do.
#[derive(Clone, Debug)]
pub struct RenderArgs {
    /// The packet file (64-byte packets back to back).
    pub packets: PathBuf,
    /// The calibration file (JSON Lines or a JSON array of calibrations).
    pub calibration: PathBuf,
    /// The avatar.
    pub avatar: String,
    /// A directory for PNG frames, or a `.y4m` path.
    pub out: PathBuf,
    /// Picture size.
    pub size: (u32, u32),
    /// Frame rate written into a Y4M.
    pub fps: f32,
}

enum Out {
    Pngs(PathBuf),
    Y4m(ColorY4mWriter<std::io::BufWriter<std::fs::File>>),
}

/// Render a packet file.
pub fn render(args: &RenderArgs) -> anyhow::Result<()> {
    let file = std::fs::read(&args.packets)
        .with_context(|| format!("reading the packet file {}", args.packets.display()))?;
    let text = std::fs::read_to_string(&args.calibration)
        .with_context(|| format!("reading the calibration file {}", args.calibration.display()))?;
    let calibs: HashMap<u8, _> = read_calibrations(&text)
        .with_context(|| format!("in {}", args.calibration.display()))?
        .into_iter()
        .map(|c| (c.epoch, c))
        .collect();
    let loaded = load_avatar(&args.avatar).with_context(|| format!("--avatar {}", args.avatar))?;
    let (w, h) = args.size;
    let mut headless =
        Headless::new(loaded.mesh.clone(), loaded.framing, w, h).context("setting up the renderer")?;
    let mut out = if args
        .out
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("y4m"))
    {
        let f =
            std::fs::File::create(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
        if !(args.fps.is_finite() && args.fps > 0.0) {
            bail!("--fps must be a positive number of frames per second");
        }
        let fps = (args.fps * 1000.0).round() as u32;
        Out::Y4m(ColorY4mWriter::new(std::io::BufWriter::new(f), w, h, fps, 1000)?)
    } else {
        std::fs::create_dir_all(&args.out)
            .with_context(|| format!("creating the output directory {}", args.out.display()))?;
        Out::Pngs(args.out.clone())
    };
    let mut pipeline = Pipeline::new(loaded.avatar, ConcealConfig::default());
    let total = file.len() / 64;
    let tty = std::io::stderr().is_terminal();
    let t0 = Instant::now();
    let started = Instant::now();
    let (mut epoch, mut first_ms, mut last_ms) = (0u8, None::<u64>, 0u64);
    let (mut rendered, mut unreadable) = (0usize, 0usize);
    let mut missing = Vec::new();
    for (k, p) in packets(&file).enumerate() {
        let bytes = match p {
            Ok(b) => b,
            Err(e) => {
                eprintln!("facecast-receiver: the packet file ends in a partial packet ({e}); ignored");
                break;
            }
        };
        let Ok(header) = peek(bytes) else {
            unreadable += 1;
            continue;
        };
        let ms = match first_ms {
            None => {
                first_ms = Some(header.time_ms as u64);
                header.time_ms as u64
            }
            Some(_) => extend(last_ms, header.time_ms as u64, 20),
        };
        last_ms = ms;
        let now = t0 + Duration::from_millis(ms.saturating_sub(first_ms.unwrap_or(0)));
        if header.epoch != epoch && header.epoch != 0 {
            match calibs.get(&header.epoch) {
                Some(c) => {
                    pipeline
                        .push_calibration(c.clone(), now)
                        .map_err(|why| anyhow::anyhow!("calibration of epoch {}: {why}", header.epoch))?;
                    epoch = header.epoch;
                }
                None if !missing.contains(&header.epoch) => {
                    missing.push(header.epoch);
                    eprintln!(
                        "facecast-receiver: packet {k} is of calibration epoch {}, which {} does not hold; its frames are held until it comes",
                        header.epoch,
                        args.calibration.display()
                    );
                }
                None => {}
            }
        }
        pipeline.push_datagram(bytes, now);
        let img = headless.render(pipeline.frame_at(now).posed)?;
        match &mut out {
            Out::Pngs(dir) => img.write_png(&dir.join(format!("frame_{rendered:05}.png")))?,
            Out::Y4m(w) => w.write(&img)?,
        }
        rendered += 1;
        if tty && (rendered % 10 == 0 || k + 1 == total) {
            eprint!("\r\x1b[Krendering: {}/{total} packets", k + 1);
        }
    }
    if let Out::Y4m(w) = out {
        w.finish()?;
    }
    if tty {
        eprintln!();
    }
    let s = pipeline.stats();
    let per = started.elapsed().as_secs_f64() / rendered.max(1) as f64;
    println!(
        "{rendered} frames rendered to {} ({:.1} ms each); {} delivered, {} lost, {} malformed, {unreadable} without a header",
        args.out.display(),
        per * 1e3,
        s.order.delivered,
        s.order.lost,
        s.order.malformed
    );
    if rendered == 0 {
        bail!(
            "no packet in {} could be read; is it a facecast packet file?",
            args.packets.display()
        );
    }
    Ok(())
}

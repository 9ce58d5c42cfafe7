//! The receiver daemons as library functions: `listen` (a call over QUIC) and `render`
//! (a packet file offline). The `facecast-receiver` binary parses flags and calls them;
//! `facecast demo` and `facecast call` call them in-process. This is application code:
//! it reads the clock and owns sockets and threads, and reports with `anyhow`.

pub mod display;
pub mod guard;
pub mod listen;
pub mod live;
pub mod offline;
pub mod shown;
pub mod stats;
pub mod worker;

/// Parse `WIDTHxHEIGHT`.
pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("`{s}` is not WIDTHxHEIGHT, e.g. 640x480"))?;
    let p = |v: &str| {
        v.trim()
            .parse::<u32>()
            .map_err(|_| format!("`{s}` is not WIDTHxHEIGHT, e.g. 640x480"))
    };
    let (w, h) = (p(w)?, p(h)?);
    if w == 0 || h == 0 || w > 8192 || h > 8192 {
        return Err(format!("`{s}`: each side must be 1 to 8192 pixels"));
    }
    Ok((w, h))
}

#[cfg(test)]
mod tests {
    #[test]
    fn sizes() {
        assert_eq!(super::parse_size("640x480"), Ok((640, 480)));
        assert!(super::parse_size("640").is_err());
        assert!(super::parse_size("0x480").is_err());
        assert!(super::parse_size("axb").is_err());
    }
}

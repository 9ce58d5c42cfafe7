//! `facecast`: the loopback demo, calls between machines, evaluation and benches.

fn main() -> std::process::ExitCode {
    eprintln!("facecast: the demo is not built yet; see the README for what exists so far.");
    std::process::ExitCode::FAILURE
}

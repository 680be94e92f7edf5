//! `ridelab`: run reports from the command line, or serve the app and API.

fn main() -> std::process::ExitCode {
    let args: Vec<String> = std::env::args().collect();
    // Not `stdout().lock()`: the server logs from other threads for as long as it runs.
    match ridelab_server::cli::try_main(&args, &mut std::io::stdout()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("ridelab: {e}");
            std::process::ExitCode::from(e.exit_code())
        }
    }
}

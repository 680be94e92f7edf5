//! A fixed workload for profilers: `valgrind --tool=callgrind target/release/examples/profile [mode]`.
fn main() {
    let mode = std::env::args().nth(1).and_then(|m| ridelab_core::Mode::parse(&m)).unwrap_or(ridelab_core::Mode::None);
    let s = ridelab_core::presets::case1();
    let mut acc = 0.0;
    for _ in 0..3 {
        acc += ridelab_core::run(&s, mode).unwrap().metrics.cabin_acc_rms;
    }
    println!("{acc}");
}

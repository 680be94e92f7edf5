//! Print the FMU's modelDescription.xml (`cargo xtask fmu` writes it into the archive).

fn main() {
    print!("{}", ridelab_fmu::model_description());
}

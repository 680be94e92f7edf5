//! Eigenvalues of the plant's Jacobian at static equilibrium: what bounds the fixed step.
//! `cargo run --release -p ridelab-model --example stiffness [preset] [none|prc]`
use ridelab_model::physics::plant::{Circuit, Plant, N};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let s = ridelab_model::presets::preset(args.get(1).map(|s| s.as_str()).unwrap_or("case1")).expect("preset");
    let circuit = if args.get(2).map(|s| s.as_str()) == Some("prc") { Circuit::Passive } else { Circuit::Valve };
    let plant = Plant::new(&s, circuit);
    let x0 = plant.equilibrium(s.cylinder.rod_pressure_static).unwrap();
    let mut jac = nalgebra::SMatrix::<f64, N, N>::zeros();
    for j in 0..N {
        let h = 1e-7 * x0[j].abs().max(1e-6);
        let (mut xp, mut xm) = (x0, x0);
        xp[j] += h;
        xm[j] -= h;
        let (mut fp, mut fm) = ([0.0; N], [0.0; N]);
        plant.rates(0.0, &xp, 0.0, &mut fp, None);
        plant.rates(0.0, &xm, 0.0, &mut fm, None);
        for i in 0..N {
            jac[(i, j)] = (fp[i] - fm[i]) / (2.0 * h);
        }
    }
    let mut ev: Vec<_> = jac.complex_eigenvalues().iter().copied().collect();
    ev.sort_by(|a, b| b.norm().partial_cmp(&a.norm()).unwrap());
    for e in ev {
        println!(
            "{:>12.2} {:+12.2}i  |λ| = {:9.2} rad/s ({:7.2} Hz)  |λ|·1ms = {:.3}",
            e.re,
            e.im,
            e.norm(),
            e.norm() / std::f64::consts::TAU,
            e.norm() * 1e-3
        );
    }
}

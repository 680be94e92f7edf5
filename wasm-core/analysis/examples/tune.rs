//! Tuning of the presets' ARC gains (controller gains only; the physics stays at its
//! defaults): a grid over the filter's gains, then Nelder–Mead (argmin) in log coordinates
//! from the three best grid points; the PD variants start from the filter-only optimum with a
//! grid over Kp, Kd and X. docs/model.md §10.2.
//!
//! `cargo run --release -p ridelab-analysis --example tune -- [PRESET ...] [--variant V]`
//! with V one of filter, short, long, fast (default: all four). Prints, per preset and
//! variant, the tuned gains as a `Gains` literal and their cab / p_L change and boom drift.
//!
//! Objective: cabin_acc_rms change + W·pressure_load_rms change against no control (%, W from
//! RIDELAB_TUNE_W, default 0.5), with penalties outside the constraints: a failed run;
//! |boom final deviation| > 0.2° with the PD (0.5° without); with the PD, a cab RMS worse than
//! the filter-only optimum's; no 6 dB gain margin (the run with every controller gain doubled
//! does not come to rest, `study::settles`).
//!
//! `--physics` instead compares the contact options (slope force on/off, contact patch
//! 0/0.3 m) on case 1 and case 2 with the filter re-tuned for each: the evidence behind their
//! defaults (docs/model.md §3.3).
// Native only (argmin and rayon are native dev-dependencies); on wasm32 it is an empty program.
#[cfg(target_arch = "wasm32")]
fn main() {}

#[cfg(not(target_arch = "wasm32"))]
fn main() {
    tuner::main()
}

#[cfg(not(target_arch = "wasm32"))]
mod tuner {
    use argmin::core::{CostFunction, Error, Executor};
    use argmin::solver::neldermead::NelderMead;
    use rayon::prelude::*;
    use ridelab_model::{presets, run, Metrics, Mode, Scenario};

    /// The searched coordinates, each in ln space, with its box.
    #[derive(Clone, Copy, Debug, PartialEq)]
    enum Var {
        Tau,
        Kf,
        Raising,
        Kp,
        Kd,
        X,
        T,
    }

    impl Var {
        fn bounds(self) -> (f64, f64) {
            match self {
                // τ ≥ T_s/2 (1 ms at the default 2 ms): below it the Tustin pole (2τ − T_s)/(2τ + T_s)
                // turns negative and the filter rings at the Nyquist frequency.
                Var::Tau => (1e-3, 0.5),
                Var::Kf => (1e-9, 1e-5),
                Var::Raising => (0.01, 1.0),
                Var::Kp => (1.0, 1000.0),
                Var::Kd => (0.01, 100.0),
                Var::X => (0.01, 10.0),
                Var::T => (0.02, 3.0),
            }
        }
        fn set(self, s: &mut Scenario, v: f64) {
            let (lo, hi) = self.bounds();
            let v = v.clamp(lo, hi);
            let a = &mut s.arc;
            match self {
                Var::Tau => a.filter_tau = v,
                Var::Kf => a.filter_gain = v,
                Var::Raising => a.raising_gain = v,
                Var::Kp => a.kp = v,
                Var::Kd => a.kd = v,
                Var::X => a.threshold = v,
                Var::T => a.period = v,
            }
        }
    }

    /// One tuning problem: a base scenario (controller structure set), the free variables, the
    /// no-control metrics and the constraints.
    struct Problem {
        base: Scenario,
        vars: Vec<Var>,
        none: Metrics,
        drift_max: f64,
        cab_cap: Option<f64>,
    }

    /// An evaluated candidate: cab %, p_L %, final drift (deg), objective.
    #[derive(Clone, Copy, Debug)]
    struct Eval {
        cab: f64,
        pl: f64,
        drift: f64,
        cost: f64,
    }

    impl Problem {
        fn scenario(&self, ln: &[f64]) -> Scenario {
            let mut s = self.base.clone();
            for (v, x) in self.vars.iter().zip(ln) {
                v.set(&mut s, x.exp());
            }
            s
        }
        fn eval(&self, ln: &[f64]) -> Eval {
            let s = self.scenario(ln);
            let Ok(r) = run(&s, Mode::Arc) else {
                return Eval { cab: f64::NAN, pl: f64::NAN, drift: f64::NAN, cost: 1e3 };
            };
            let m = r.metrics;
            let cab = 100.0 * (m.cabin_acc_rms / self.none.cabin_acc_rms - 1.0);
            let pl = 100.0 * (m.pressure_load_rms / self.none.pressure_load_rms - 1.0);
            let drift = m.boom_angle_final_dev_deg;
            let mut cost = cab + pl_weight() * pl;
            cost += 100.0 * (drift.abs() - self.drift_max).max(0.0);
            if let Some(cap) = self.cab_cap {
                cost += 10.0 * (cab - cap).max(0.0);
            }
            // A 6 dB gain margin: with every gain doubled the loop must still come to rest.
            // On a random road the machine never comes to rest: probe the loop on the bump.
            let mut probe = s.clone();
            if matches!(probe.road.front, ridelab_model::scenario::Profile::Iso8608 { .. }) {
                probe.road = Default::default();
                probe.sim.duration = 10.0;
            }
            // (Probed at 2× and 2.2×: the optimum sits on this constraint, rounding the gains
            // to four figures must not cross it, and the gate makes the test non-monotonic.)
            let doubled = ridelab_analysis::study::doubled_gains(&probe);
            let mut more = doubled.clone();
            more.arc.filter_gain *= 1.1;
            more.arc.kp *= 1.1;
            more.arc.kd *= 1.1;
            if !(ridelab_analysis::study::settles(&doubled) && ridelab_analysis::study::settles(&more)) {
                cost += 100.0;
            }
            // Outside the box counts as its edge plus a pull back inside.
            for (v, x) in self.vars.iter().zip(ln) {
                let (lo, hi) = v.bounds();
                cost += 10.0 * ((lo.ln() - x).max(0.0) + (x - hi.ln()).max(0.0));
            }
            Eval { cab, pl, drift, cost }
        }
    }

    impl CostFunction for &Problem {
        type Param = Vec<f64>;
        type Output = f64;
        fn cost(&self, p: &Vec<f64>) -> Result<f64, Error> {
            Ok(self.eval(p).cost)
        }
    }

    /// Weight of the p_L change in the objective: RIDELAB_TUNE_W, default 0.5.
    fn pl_weight() -> f64 {
        std::env::var("RIDELAB_TUNE_W").ok().and_then(|v| v.parse().ok()).unwrap_or(0.5)
    }

    /// ln-spaced values from lo to hi, n of them.
    fn logspace(lo: f64, hi: f64, n: usize) -> Vec<f64> {
        (0..n).map(|i| lo.ln() + (hi / lo).ln() * i as f64 / (n - 1).max(1) as f64).collect()
    }

    /// Every combination of the axes (ln values).
    fn grid(axes: &[Vec<f64>]) -> Vec<Vec<f64>> {
        axes.iter().fold(vec![vec![]], |acc, axis| {
            acc.iter().flat_map(|p| axis.iter().map(move |x| [p.as_slice(), &[*x]].concat())).collect()
        })
    }

    /// Grid (ln points, rayon), then Nelder–Mead from the three best points; the best found.
    fn tune(p: &Problem, points: Vec<Vec<f64>>) -> (Vec<f64>, Eval) {
        let mut evals: Vec<(Vec<f64>, Eval)> = points.into_par_iter().map(|x| (x.clone(), p.eval(&x))).collect();
        evals.sort_by(|a, b| a.1.cost.total_cmp(&b.1.cost));
        let starts: Vec<Vec<f64>> = evals.iter().take(3).map(|e| e.0.clone()).collect();
        let refined: Vec<(Vec<f64>, Eval)> = starts
            .into_par_iter()
            .map(|x0| {
                let n = x0.len();
                let mut simplex = vec![x0.clone()];
                for i in 0..n {
                    let mut x = x0.clone();
                    x[i] += 0.25;
                    simplex.push(x);
                }
                let solver = NelderMead::new(simplex).with_sd_tolerance(1e-4).expect("tolerance");
                let res = Executor::new(p, solver).configure(|s| s.max_iters(120)).run().expect("nelder-mead");
                let best = res.state.best_param.clone().unwrap_or(x0);
                let e = p.eval(&best);
                (best, e)
            })
            .collect();
        refined.into_iter().chain(evals.into_iter().take(1)).min_by(|a, b| a.1.cost.total_cmp(&b.1.cost)).unwrap()
    }

    const FILTER_VARS: [Var; 3] = [Var::Tau, Var::Kf, Var::Raising];

    /// The filter-only optimum of a scenario (PD off, lowering gain 1).
    fn tune_filter(s: &Scenario, none: &Metrics) -> (Scenario, Eval) {
        let mut base = s.clone();
        base.arc.pd_enabled = false;
        base.arc.lowering_gain = 1.0;
        let p = Problem { base, vars: FILTER_VARS.to_vec(), none: none.clone(), drift_max: 0.5, cab_cap: None };
        let axes = vec![logspace(1e-3, 0.2, 12), logspace(1e-8, 2e-6, 25), logspace(0.1, 1.0, 6)];
        let (x, e) = tune(&p, grid(&axes));
        (p.scenario(&x), e)
    }

    /// The complete controller from the filter-only optimum `filt`: PD gains (and T unless
    /// fixed) searched, then everything refined.
    fn tune_pd(filt: &Scenario, none: &Metrics, period: Option<f64>, cab_cap: f64) -> (Scenario, Eval) {
        let mut base = filt.clone();
        base.arc.pd_enabled = true;
        let mut vars = FILTER_VARS.to_vec();
        vars.extend([Var::Kp, Var::Kd, Var::X]);
        let ln = |v: f64| v.ln();
        let fixed = [ln(base.arc.filter_tau), ln(base.arc.filter_gain), ln(base.arc.raising_gain)];
        let mut axes: Vec<Vec<f64>> = fixed.iter().map(|x| vec![*x]).collect();
        axes.extend([logspace(5.0, 300.0, 8), logspace(0.1, 20.0, 6), logspace(0.05, 5.0, 8)]);
        match period {
            Some(t) => base.arc.period = t,
            None => {
                vars.push(Var::T);
                axes.push(logspace(0.05, 1.5, 3));
            }
        }
        let p = Problem { base, vars, none: none.clone(), drift_max: 0.2, cab_cap: Some(cab_cap) };
        let (x, e) = tune(&p, grid(&axes));
        (p.scenario(&x), e)
    }

    fn gains_literal(s: &Scenario) -> String {
        let a = &s.arc;
        format!(
            "Gains {{ filter_gain: {:.3e}, filter_tau: {:.4}, raising_gain: {:.3}, kp: {:.3}, kd: {:.3}, period: {:.3}, threshold: {:.3} }}",
            a.filter_gain, a.filter_tau, a.raising_gain, a.kp, a.kd, a.period, a.threshold
        )
    }

    fn report(name: &str, variant: &str, s: &Scenario, e: &Eval) {
        println!(
            "{name:14} {variant:7} cab {:+6.1} % p_L {:+6.1} % drift {:+.3} deg | {}",
            e.cab,
            e.pl,
            e.drift,
            gains_literal(s)
        );
    }

    fn physics() {
        println!(
            "slope_force contact_length | case  none cab RMS  none cab p-p | filter-only cab % p_L % | tau K_f raising"
        );
        for (slope, patch) in [(false, 0.0), (true, 0.0), (false, 0.3), (true, 0.3)] {
            for name in ["case1", "case2"] {
                let mut s = presets::preset(name).unwrap();
                s.tires.slope_force = slope;
                s.tires.contact_length = patch;
                let none = run(&s, Mode::None).unwrap().metrics;
                let (f, e) = tune_filter(&s, &none);
                println!(
                    "{slope:5} {patch:.1} | {name} {:.3} {:.2} | {:+.1} {:+.1} | {:.4} {:.3e} {:.3}",
                    none.cabin_acc_rms,
                    none.cabin_acc_peak_to_peak,
                    e.cab,
                    e.pl,
                    f.arc.filter_tau,
                    f.arc.filter_gain,
                    f.arc.raising_gain
                );
            }
        }
    }

    pub fn main() {
        let args: Vec<String> = std::env::args().skip(1).collect();
        if args.iter().any(|a| a == "--physics") {
            return physics();
        }
        let variant = args.iter().position(|a| a == "--variant").and_then(|i| args.get(i + 1)).cloned();
        let names: Vec<&str> = args
            .iter()
            .enumerate()
            .filter(|(i, a)| !a.starts_with("--") && (*i == 0 || args[i - 1] != "--variant"))
            .map(|(_, a)| a.as_str())
            .collect();
        let names = if names.is_empty() { vec!["case1", "case2", "case1_loaded", "case2_loaded"] } else { names };
        let want = |v: &str| variant.as_deref().is_none_or(|w| w == v);
        for name in names {
            let mut s = presets::preset(name).unwrap_or_else(|| panic!("no preset {name}"));
            // What-if valves: RIDELAB_TUNE_WN (rad/s) and RIDELAB_TUNE_K (m³/(s·V)).
            let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<f64>().ok());
            if let Some(wn) = env("RIDELAB_TUNE_WN") {
                s.valve.natural_frequency = wn;
            }
            if let Some(k) = env("RIDELAB_TUNE_K") {
                s.valve.flow_gain = k;
            }
            // What-if controller sample time: RIDELAB_TUNE_TS (s, a multiple of sim.dt).
            if let Some(ts) = env("RIDELAB_TUNE_TS") {
                s.arc.sample_time = ts;
            }
            let none = run(&s, Mode::None).expect("no-control run").metrics;
            let (filt, fe) = tune_filter(&s, &none);
            if want("filter") {
                report(name, "filter", &filt, &fe);
            }
            if want("short") {
                let (t, e) = tune_pd(&filt, &none, Some(0.1), fe.cab);
                report(name, "short", &t, &e);
            }
            if want("long") {
                let (t, e) = tune_pd(&filt, &none, Some(1.0), fe.cab);
                report(name, "long", &t, &e);
            }
            if want("fast") {
                let mut fast = s.clone();
                fast.valve.natural_frequency = 2.0 * std::f64::consts::PI * 20.0;
                let none_f = none.clone();
                let (ff, ffe) = tune_filter(&fast, &none_f);
                let (t, e) = tune_pd(&ff, &none_f, None, ffe.cab);
                report(name, "fast", &t, &e);
            }
        }
    }
}

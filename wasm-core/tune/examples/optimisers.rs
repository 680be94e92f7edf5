//! The optimiser comparison behind the auto-tuner's choice (docs/model.md §19.3): on a tuning
//! problem (default docs/tunings/case1.json: seven gains, the least ISO a_w with p_L and drift
//! limits and the 6 dB gain margin), each optimiser gets the same budget of evaluations, from
//! the same start, for several seeds; printed: the best feasible objective each found, and
//! how many of its evaluations were feasible.
//!
//! `cargo run --release -p ridelab-tune --example optimisers -- [SPEC.json] [--budget N] [--seeds K]`
//!
//! - CMA-ES as the tuner runs it (`tune::tune`: restarts from the best feasible point);
//! - CMA-ES, one run (`restarts: 1`);
//! - Nelder–Mead (argmin), simplex of 0.1 of each range around the start;
//! - particle swarm (argmin), 20 particles over the box;
//! - random search, uniform over the box.
//!
//! Bayesian optimisation (egobox) is not in it: it is made for evaluations that cost seconds to
//! hours, where fitting a Gaussian process to every point is cheap beside them; here an
//! evaluation costs about 10 ms and the budget is thousands, where the process's O(n³) fit
//! would cost more than the simulations.
#[cfg(target_arch = "wasm32")]
fn main() {}

#[cfg(not(target_arch = "wasm32"))]
fn main() {
    compare::main()
}

#[cfg(not(target_arch = "wasm32"))]
mod compare {
    use argmin::core::{CostFunction, Error, Executor};
    use argmin::solver::neldermead::NelderMead;
    use argmin::solver::particleswarm::ParticleSwarm;
    use rand::{Rng, SeedableRng};
    use ridelab_tune::{prepare, tune, Problem, TuneSpec};
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Mutex;

    /// Counts evaluations and keeps the best feasible objective within the budget.
    struct Budgeted<'a> {
        problem: &'a Problem,
        budget: usize,
        used: AtomicUsize,
        feasible: AtomicUsize,
        best: Mutex<f64>,
    }

    impl<'a> Budgeted<'a> {
        fn new(problem: &'a Problem, budget: usize) -> Self {
            Budgeted {
                problem,
                budget,
                used: AtomicUsize::new(0),
                feasible: AtomicUsize::new(0),
                best: Mutex::new(f64::INFINITY),
            }
        }
        fn eval(&self, z: &[f64]) -> f64 {
            if self.used.fetch_add(1, Ordering::Relaxed) >= self.budget {
                return 1e12;
            }
            let (g, p) = self.problem.cost(z).expect("the baseline runs");
            if p.feasible {
                self.feasible.fetch_add(1, Ordering::Relaxed);
                let mut b = self.best.lock().unwrap();
                *b = b.min(p.objectives[0].unwrap_or(f64::INFINITY));
            }
            g
        }
        fn outcome(&self) -> (f64, usize) {
            (*self.best.lock().unwrap(), self.feasible.load(Ordering::Relaxed))
        }
    }

    impl CostFunction for Budgeted<'_> {
        type Param = Vec<f64>;
        type Output = f64;
        fn cost(&self, z: &Vec<f64>) -> Result<f64, Error> {
            Ok(self.eval(z))
        }
    }

    fn arg(args: &[String], flag: &str, default: usize) -> usize {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1))
            .and_then(|v| v.parse().ok())
            .unwrap_or(default)
    }

    pub fn main() {
        let args: Vec<String> = std::env::args().skip(1).collect();
        let path = args
            .iter()
            .find(|a| a.ends_with(".json"))
            .cloned()
            .unwrap_or_else(|| concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/tunings/case1.json").into());
        let (budget, seeds) = (arg(&args, "--budget", 600), arg(&args, "--seeds", 3));
        let only_cma = args.iter().any(|a| a == "--cma-only");
        let text = std::fs::read_to_string(&path).expect("the spec");
        let mut spec: TuneSpec = serde_json::from_str(&text).expect("a tuning spec");
        spec.max_evaluations = budget;
        let problem = prepare(&spec).expect("a valid spec");
        let n = problem.tunables().len();
        let (reference, _) = problem.cost(problem.start()).map(|(g, p)| (p.objectives[0], g)).unwrap();
        println!("{path}: {n} gains, budget {budget} evaluations, {seeds} seeds; reference objective {reference:?}\n");
        println!("| optimiser | best feasible objective per seed | feasible evaluations per seed | wall time |");
        println!("|---|---|---|---:|");
        let row = |name: &str, run: &dyn Fn(u64) -> (f64, usize)| {
            let t = std::time::Instant::now();
            let res: Vec<(f64, usize)> = (0..seeds as u64).map(|s| run(s + 1)).collect();
            let best: Vec<String> = res.iter().map(|r| format!("{:.2}", r.0)).collect();
            let feas: Vec<String> = res.iter().map(|r| r.1.to_string()).collect();
            println!("| {name} | {} | {} | {:.1} s |", best.join(", "), feas.join(", "), t.elapsed().as_secs_f64());
        };
        let cma = |restarts: usize| {
            let spec = &spec;
            move |seed: u64| {
                let mut s = spec.clone();
                s.seed = seed;
                s.restarts = Some(restarts);
                let p = prepare(&s).unwrap();
                let r = tune(&p, &|_| {}, None).unwrap();
                (r.best(0).and_then(|b| b.objectives[0]).unwrap_or(f64::INFINITY), r.feasible)
            }
        };
        row("CMA-ES, restarts (the tuner)", &cma(3));
        row("CMA-ES, one run", &cma(1));
        if only_cma {
            return;
        }
        row("Nelder–Mead (argmin)", &|seed| {
            let b = Budgeted::new(&problem, budget);
            // The simplex: the start and a step of 0.1 along each axis (its sign by the seed).
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let x0 = problem.start().to_vec();
            let mut simplex = vec![x0.clone()];
            for i in 0..n {
                let mut x = x0.clone();
                x[i] += if rng.random::<bool>() { 0.1 } else { -0.1 };
                simplex.push(x);
            }
            let nm = NelderMead::new(simplex).with_sd_tolerance(1e-10).unwrap();
            let _ = Executor::new(&b, nm).configure(|s| s.max_iters(budget as u64)).run();
            b.outcome()
        });
        row("particle swarm (argmin, 20 particles)", &|seed| {
            let b = Budgeted::new(&problem, budget);
            let pso = ParticleSwarm::new((vec![0.0; n], vec![1.0; n]), 20).with_rng_generator(swarm_rng(seed));
            let _ = Executor::new(&b, pso).configure(|s| s.max_iters((budget / 20) as u64)).run();
            b.outcome()
        });
        row("random search", &|seed| {
            let b = Budgeted::new(&problem, budget);
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            for _ in 0..budget {
                let z: Vec<f64> = (0..n).map(|_| rng.random::<f64>()).collect();
                b.eval(&z);
            }
            b.outcome()
        });
    }

    fn swarm_rng(seed: u64) -> rand_chacha::ChaCha8Rng {
        rand_chacha::ChaCha8Rng::seed_from_u64(seed)
    }

    impl CostFunction for &Budgeted<'_> {
        type Param = Vec<f64>;
        type Output = f64;
        fn cost(&self, z: &Vec<f64>) -> Result<f64, Error> {
            Ok(self.eval(z))
        }
    }
}

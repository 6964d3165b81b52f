//! RNEA, CRBA and ABA of a built-in robot in a loop, for a profiler (instruction counts do not
//! depend on what else the machine runs):
//!
//! ```sh
//! cargo build --release -p tdectl-model --example dynamics_profile
//! valgrind --tool=callgrind --toggle-collect='*dynamics*aba*' \
//!     target/release/examples/dynamics_profile iiwa14 aba 2000
//! ```
//!
//! Arguments: robot (default `iiwa14`), `rnea`, `crba`, `aba` or `all` (default), calls (default
//! 2000). The states are a fixed pseudo-random sequence; the printed sum of the outputs tells two
//! builds' results apart.

use tdectl_model::{aba, crba, rnea, robots, Data};

/// A deterministic sequence in [−1, 1) (a 64-bit LCG's top bits).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let robot = args.get(1).map_or("iiwa14", |s| s.as_str());
    let which = args.get(2).map_or("all", |s| s.as_str());
    let calls: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(2000);
    let model = match robots::load(robot) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("{robot}: {e}");
            std::process::exit(2);
        }
    };
    let n = model.nv();
    let mut data = Data::new(&model);
    let mut rng = Lcg(1);
    let (mut q, mut v, mut a) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut sum = 0.0;
    for _ in 0..calls {
        for i in 0..n {
            q[i] = 2.0 * rng.next();
            v[i] = rng.next();
            a[i] = 5.0 * rng.next();
        }
        if which == "rnea" || which == "all" {
            sum += rnea(&model, &mut data, &q, &v, &a).map(|t| t.sum()).unwrap_or(f64::NAN);
        }
        if which == "crba" || which == "all" {
            sum += crba(&model, &mut data, &q).map(|m| m.sum()).unwrap_or(f64::NAN);
        }
        if which == "aba" || which == "all" {
            sum += aba(&model, &mut data, &q, &v, &a).map(|d| d.sum()).unwrap_or(f64::NAN);
        }
    }
    println!("{which} on {robot}, {calls} calls: sum of the outputs {sum:.17e}");
}

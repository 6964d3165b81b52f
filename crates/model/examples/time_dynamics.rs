//! Times RNEA, CRBA, ABA and a frame Jacobian over a file of states, for the side-by-side
//! comparison with Pinocchio (`tools/sidebyside/`, which writes the states and runs the same loop
//! in C++).
//!
//! ```text
//! cargo run --release -p tdectl-model --example time_dynamics -- \
//!     --urdf robots/iiwa14.urdf --frame tcp --states STATES [--lock JOINT=VALUE]... \
//!     [--reps R] [--values FILE]
//! ```
//!
//! STATES is text: the first line `n count`, then per state four lines of n numbers each: q, q̇,
//! q̈ (input of RNEA) and τ (input of ABA). `--values FILE` writes, per state, one line each of
//! RNEA's τ, CRBA's M (row-major, full symmetric), ABA's q̈ and the 6×n Jacobian (row-major,
//! linear rows first, world axes), for the agreement check. Prints one JSON object: the movable
//! joints in order and, per function, the time of one call in ns (`min` and `median` over the
//! R passes over all states; a pass times the loop over all states once).

use std::hint::black_box;
use std::io::Write;
use std::time::Instant;
use tdectl_model::{aba, crba, frame_jacobian, rnea, Data, Model};

struct Args {
    urdf: String,
    frame: String,
    states: String,
    locks: Vec<(String, f64)>,
    reps: usize,
    values: Option<String>,
}

fn parse_args() -> Result<Args, String> {
    let mut a = Args {
        urdf: String::new(),
        frame: String::new(),
        states: String::new(),
        locks: Vec::new(),
        reps: 20,
        values: None,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or_else(|| format!("{flag} needs a value"));
        match flag.as_str() {
            "--urdf" => a.urdf = value()?,
            "--frame" => a.frame = value()?,
            "--states" => a.states = value()?,
            "--reps" => a.reps = value()?.parse().map_err(|e| format!("--reps: {e}"))?,
            "--values" => a.values = Some(value()?),
            "--lock" => {
                let v = value()?;
                let (name, q) = v.split_once('=').ok_or("--lock takes JOINT=VALUE")?;
                let q: f64 = q.parse().map_err(|e| format!("--lock {v}: {e}"))?;
                a.locks.push((name.to_string(), q));
            }
            other => return Err(format!("unknown argument {other}")),
        }
    }
    if a.urdf.is_empty() || a.frame.is_empty() || a.states.is_empty() || a.reps == 0 {
        return Err("need --urdf, --frame, --states (and --reps > 0)".into());
    }
    Ok(a)
}

/// The states: (q, v, a, tau) per state.
type State = [Vec<f64>; 4];

fn read_states(path: &str, n: usize) -> Result<Vec<State>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
    let mut nums = text.split_whitespace().map(|t| t.parse::<f64>());
    let mut next = || -> Result<f64, String> {
        nums.next().ok_or_else(|| format!("{path}: ends early"))?.map_err(|e| format!("{path}: {e}"))
    };
    let nf = next()? as usize;
    let count = next()? as usize;
    if nf != n {
        return Err(format!("{path}: states of {nf} joints, the model has {n}"));
    }
    let mut states = Vec::with_capacity(count);
    for _ in 0..count {
        let mut s: State = Default::default();
        for part in &mut s {
            *part = (0..n).map(|_| next()).collect::<Result<_, _>>()?;
        }
        states.push(s);
    }
    Ok(states)
}

/// ns per call: (min, median) over `reps` passes of `f` over all states.
fn time(reps: usize, states: &[State], mut f: impl FnMut(&State)) -> (f64, f64) {
    for s in states {
        f(s); // warm-up pass
    }
    let mut per_call: Vec<f64> = (0..reps)
        .map(|_| {
            let t0 = Instant::now();
            for s in states {
                f(black_box(s));
            }
            t0.elapsed().as_secs_f64() * 1e9 / states.len() as f64
        })
        .collect();
    per_call.sort_by(f64::total_cmp);
    (per_call[0], per_call[reps / 2])
}

fn run() -> Result<(), String> {
    let args = parse_args()?;
    let locks: Vec<(&str, f64)> = args.locks.iter().map(|(n, q)| (n.as_str(), *q)).collect();
    let model = Model::from_urdf_file_locked(&args.urdf, &locks).map_err(|e| e.to_string())?;
    let frame = model.frame_id(&args.frame).map_err(|e| e.to_string())?;
    let n = model.nv();
    let states = read_states(&args.states, n)?;
    let mut data = Data::new(&model);
    let err = |e: tdectl_model::ModelError| e.to_string();

    if let Some(path) = &args.values {
        let mut out =
            std::io::BufWriter::new(std::fs::File::create(path).map_err(|e| format!("{path}: {e}"))?);
        let mut line = |v: &mut dyn Iterator<Item = f64>| -> Result<(), String> {
            let s: Vec<String> = v.map(|x| format!("{x:.17e}")).collect();
            writeln!(out, "{}", s.join(" ")).map_err(|e| e.to_string())
        };
        for [q, v, a, tau] in &states {
            line(&mut rnea(&model, &mut data, q, v, a).map_err(err)?.iter().copied())?;
            let m = crba(&model, &mut data, q).map_err(err)?;
            line(&mut (0..n).flat_map(|r| (0..n).map(move |c| m[(r, c)])))?;
            line(&mut aba(&model, &mut data, q, v, tau).map_err(err)?.iter().copied())?;
            let j = frame_jacobian(&model, &mut data, q, frame).map_err(err)?;
            line(&mut (0..6).flat_map(|r| (0..n).map(move |c| j[(r, c)])))?;
        }
    }

    let reps = args.reps;
    let rnea_t = time(reps, &states, |[q, v, a, _]| {
        black_box(rnea(&model, &mut data, q, v, a).unwrap());
    });
    let crba_t = time(reps, &states, |[q, ..]| {
        black_box(crba(&model, &mut data, q).unwrap());
    });
    let aba_t = time(reps, &states, |[q, v, _, tau]| {
        black_box(aba(&model, &mut data, q, v, tau).unwrap());
    });
    let jac_t = time(reps, &states, |[q, ..]| {
        black_box(frame_jacobian(&model, &mut data, q, frame).unwrap());
    });
    let joints: Vec<String> = model.joint_names().map(|j| format!("\"{j}\"")).collect();
    let entry = |name: &str, (min, med): (f64, f64)| {
        format!("\"{name}\": {{\"min\": {min:.2}, \"median\": {med:.2}}}")
    };
    println!(
        "{{\"nv\": {n}, \"states\": {}, \"reps\": {reps}, \"joints\": [{}], \"ns_per_call\": {{{}, {}, {}, {}}}}}",
        states.len(),
        joints.join(", "),
        entry("rnea", rnea_t),
        entry("crba", crba_t),
        entry("aba", aba_t),
        entry("frame_jacobian", jac_t)
    );
    Ok(())
}

fn main() {
    if let Err(e) = run() {
        eprintln!("time_dynamics: {e}");
        std::process::exit(2);
    }
}

//! `fricjam bench`: engine throughput on the prepared 8000-disk scene, the race against
//! LAMMPS (`--against-lammps`), cost against N (`--scaling`) and speed against error over dt
//! (`--accuracy`), the stress protocol's step (`--walls`). See [`crate::bench`].

use crate::bench::{self, BenchRequest};
use crate::simulation::DEFAULT_SKIN;
use crate::Error;
use clap::Args;

#[derive(Args, Debug)]
pub struct BenchArgs {
    #[arg(long, default_value_t = 8000)]
    pub n: usize,
    #[arg(long, default_value_t = 0.80, allow_negative_numbers = true)]
    pub phi: f64,
    #[arg(long, default_value_t = 1e-3, allow_negative_numbers = true)]
    pub rate: f64,
    #[arg(long, default_value_t = 0.05, allow_negative_numbers = true)]
    pub dt: f64,
    #[arg(long, default_value_t = 10000)]
    pub steps: u64,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[arg(long, default_value_t = 2.0, allow_negative_numbers = true)]
    pub mu: f64,
    /// Verlet skin of the engine and, in the race, of LAMMPS (default: the engine's, chosen by
    /// this benchmark).
    #[arg(long, default_value_t = DEFAULT_SKIN, allow_negative_numbers = true)]
    pub skin: f64,
    /// Rayon threads (default: all cores); 1 runs the serial path.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Also run reference/bench.py on the same scene on 1 and 2 MPI ranks.
    #[arg(long)]
    pub against_lammps: bool,
    /// Throughput and memory for N = 2000 ... 512000 instead of the race.
    #[arg(long, conflicts_with_all = ["accuracy", "against_lammps"])]
    pub scaling: bool,
    /// Table of errors and speed over dt instead of the race.
    #[arg(long, conflicts_with = "against_lammps")]
    pub accuracy: bool,
    /// The stress protocol's step instead of the race: the scene cut into rough walls with
    /// this shear stress on the top wall, the engine against the serial step.
    #[arg(long, value_name = "SIGMA", conflicts_with_all = ["accuracy", "against_lammps", "scaling"], allow_negative_numbers = true)]
    pub walls: Option<f64>,
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: BenchArgs) -> crate::Result<()> {
    let threads = match a.threads {
        Some(0) => return Err(Error::invalid("threads", 0, "must be >= 1")),
        Some(t) if t > 1024 => return Err(Error::invalid("threads", t, "must be <= 1024")),
        Some(t) => t,
        None => rayon::current_num_threads(),
    };
    let req = BenchRequest {
        n: a.n,
        phi: a.phi,
        rate: a.rate,
        dt: a.dt,
        steps: a.steps,
        seed: a.seed,
        mu: a.mu,
        skin: a.skin,
    };
    req.validate()?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Error::Other(format!("thread pool: {e}")))?;
    if !a.json {
        println!("machine: {}", crate::io::Machine::this());
    }
    pool.install(|| {
        if let Some(sigma) = a.walls {
            if !(sigma.is_finite() && sigma >= 0.0) {
                return Err(Error::invalid("walls", sigma, "the top wall's shear stress SIGMA must be finite and >= 0 (e.g. --walls 2.5e-3)"));
            }
            walls(&req, sigma, threads, a.json)
        } else if a.scaling {
            scaling(&req, threads, a.json)
        } else if a.accuracy {
            accuracy(&req, a.json)
        } else {
            race(&req, a.against_lammps, threads, a.json)
        }
    })
}

fn race(req: &BenchRequest, against: bool, threads: usize, json: bool) -> crate::Result<()> {
    let r = bench::race(req, against, threads)?;
    if json {
        return print_json_with_provenance(&r, req);
    }
    println!(
        "scene: N = {}, phi = {}, rate = {}, dt = {}, mu = {}, skin = {}, {} steps",
        req.n, req.phi, req.rate, req.dt, req.mu, req.skin, req.steps
    );
    println!(
        "engine        {:>10.3e} atom-steps/s  ({} threads, {:.2} s wall, {:.2} s CPU, {} builds, {} pairs, sigma {:.6e} +- {:.1e}, state {})",
        r.engine_atom_steps_per_s, r.threads, r.engine_wall_s, r.engine_cpu_s, r.engine_list_builds, r.engine_pairs_listed,
        r.engine_sigma_mean, r.engine_sigma_sem, r.engine_state_hash
    );
    if let (Some(one), Some(x), Some(hash)) = (r.engine_1thread_atom_steps_per_s, r.thread_speedup, &r.engine_1thread_state_hash) {
        let same = if *hash == r.engine_state_hash { "bit-identical" } else { "DIFFERENT" };
        println!(
            "engine 1 thr  {one:>10.3e} atom-steps/s  (same scene, in turns of {} steps with the run above; state {hash}, {same})",
            bench::TURN_STEPS
        );
        println!("{} threads over 1 thread: {x:.2}", r.threads);
        if let Some((lo, mid, hi)) = bench::spread(&r.thread_speedup_by_turns) {
            println!("  in each pair of turns ({} pairs): least {lo:.2}, median {mid:.2}, most {hi:.2}", r.thread_speedup_by_turns.len());
        }
        if !r.turns.is_empty() {
            println!("  turn by turn: speed-up, the {} copies' turn after it, the throughput probe after that, each thread's busy/waiting us a step, the one thread's busy us a step:", r.threads);
            for (k, t) in r.turns.iter().enumerate() {
                let threads: Vec<String> = t.busy_wait_us_per_step.iter().map(|[busy, wait]| format!("{busy:.0}/{wait:.0}")).collect();
                let one = t.one_thread_busy_us_per_step.map_or("-".to_string(), |b| format!("{b:.0}"));
                println!("    {k:>3}: {:.2}  copies {:.2}  probe {:.2}  threads {}  one {one}", t.thread_speedup, t.copies_speedup, t.machine_throughput_speedup, threads.join(" "));
            }
        }
        println!("the threads' first particles at the end (the cut follows their measured speeds): {:?}", r.engine_thread_cut);
        if let (Some(threads), Some(one)) = (&r.engine_thread_busy_wait_us_per_step, r.engine_1thread_busy_us_per_step) {
            let each: Vec<String> = threads.iter().enumerate().map(|(t, [busy, wait])| format!("thread {t} busy {busy:.1} us, waiting {wait:.1} us")).collect();
            println!("inside the parallel regions, per step: {}; one thread busy {one:.1} us", each.join("; "));
            let busy: f64 = threads.iter().map(|t| t[0]).sum();
            let region: f64 = threads.iter().map(|t| t[0] + t[1]).sum();
            let waits = 100.0 * threads.iter().map(|t| t[1]).sum::<f64>() / region;
            let copies = r.copies_in_turns_thread_speedup.map_or(String::new(), |c| format!(" (the copies in turns: {:.2}, {} over their speed-up)", r.threads as f64 / c, r.threads));
            println!("  the threads' busy time together over one thread's: {:.2}{copies}; their waits: {waits:.1} % of their region time", busy / one);
        }
        if let Some(m) = r.machine_thread_speedup {
            println!("the machine's own {} threads over 1 on independent arithmetic, probed after each pair of turns: {m:.2}", r.threads);
        }
        if let Some(m) = r.machine_throughput_thread_speedup {
            println!("  the same on arithmetic that keeps a whole core busy (lower where the CPUs share a physical core): {m:.2}");
        }
        if let Some(c) = r.copies_in_turns_thread_speedup {
            println!("{} independent 1-thread copies of this scene at once, a turn of them after each pair of turns, over the 1-thread run: {c:.2} (the engine's threads reach {:.2} of it)", r.threads, x / c);
        }
        if let Some(c) = r.copies_thread_speedup {
            println!("the same copies over 1 copy alone, the least of two {}-step runs each way after each pair of turns (the quiet moments' ceiling): {c:.2} (the engine's threads reach {:.2} of it)", bench::COPY_STEPS, x / c);
        }
    }
    for (label, s, both, sigmas) in [
        ("LAMMPS 1 rank", r.lammps_1rank_atom_steps_per_s, r.lammps_1rank_before_after, r.lammps_1rank_sigma_before_after),
        ("LAMMPS 2 rank", r.lammps_2rank_atom_steps_per_s, r.lammps_2rank_before_after, r.lammps_2rank_sigma_before_after),
    ] {
        if let (Some(s), Some([before, after]), Some([sig, sig_after])) = (s, both, sigmas) {
            let sigma = if sig == sig_after { format!("sigma {sig:.6e} both times") } else { format!("sigma {sig:.6e} before, {sig_after:.6e} after") };
            println!("{label} {s:>10.3e} atom-steps/s  (mean of {before:.3e} before the engine and {after:.3e} after; {sigma}, neighbor skin {} as the engine's)", req.skin);
        }
    }
    if let Some(x) = r.ratio_vs_best_lammps {
        println!("ratio vs best LAMMPS: {x:.2}");
    }
    Ok(())
}

fn walls(req: &BenchRequest, sigma: f64, threads: usize, json: bool) -> crate::Result<()> {
    let r = bench::walls(req, sigma, threads)?;
    if json {
        return print_json_with_provenance(&r, req);
    }
    println!(
        "walls: N = {} ({} between the walls), phi = {}, sigma = {sigma}, dt = {}, mu = {}, {} steps, {} threads",
        r.n, r.n_bulk, req.phi, req.dt, req.mu, r.steps, r.threads
    );
    let same = if r.engine_state_hash == r.serial_state_hash && r.same_wall { "bit-identical" } else { "DIFFERENT" };
    println!("engine       {:>10.3e} atom-steps/s  (regions of {} steps; state {})", r.engine_atom_steps_per_s, bench::WALL_STRETCH, r.engine_state_hash);
    println!("serial step  {:>10.3e} atom-steps/s  (in turns of {} steps with the engine; state {}, {same})", r.serial_atom_steps_per_s, bench::TURN_STEPS, r.serial_state_hash);
    println!("engine over serial step: {:.2}; gamma_dot at the end {:.3e}, {} list builds", r.speedup, r.shear_rate_end, r.list_builds);
    Ok(())
}

fn scaling(req: &BenchRequest, threads: usize, json: bool) -> crate::Result<()> {
    let rows = bench::scaling(req, &bench::SCALING_N, threads == 1)?;
    let peak = bench::peak_rss_bytes();
    let ratio = bench::scaling_ratio(&rows, 8000, 512000);
    if json {
        return print_json_with_provenance(&serde_json::json!({ "threads": threads, "plan": bench::SCALING_PLAN, "rows": rows, "peak_rss_bytes": peak, "ratio_8000_over_512000": ratio }), req);
    }
    let plan = bench::SCALING_PLAN;
    println!(
        "threads {threads}; phi {}, rate {}, dt {}, mu {}; every size sheared {} steps untimed, then timed over the next {} steps (from a copy of that state, repeated to about {:.0e} atom-steps) in {} rounds over all sizes (ascending, then descending, in turns); the best round's throughput",
        req.phi, req.rate, req.dt, req.mu, plan.warmup_steps, plan.window_steps, plan.atom_steps_per_round, plan.rounds
    );
    println!("{:>8} {:>7} {:>7} {:>14} {:>10} {:>9} {:>7} {:>9} {:>8} {:>5}  rounds (M atom-steps/s)", "N", "repeats", "steps", "atom-steps/s", "B/particle", "pairs/N", "builds", "prep s", "prefetch", "sweep");
    for r in &rows {
        let rounds: Vec<String> = r.rounds_atom_steps_per_s.iter().map(|x| format!("{:.1}", x / 1e6)).collect();
        println!(
            "{:>8} {:>7} {:>7} {:>14.4e} {:>10.0} {:>9.3} {:>7} {:>9.1} {:>8} {:>5}  {}",
            r.n, r.window_repeats, r.steps, r.atom_steps_per_s, r.bytes_per_particle, r.pairs_per_particle, r.list_builds, r.prepare_s, yes_no(r.prefetch), yes_no(r.sweep), rounds.join(" ")
        );
    }
    println!("(builds: list builds in one run of the window; prep s: preparation and warm-up; prefetch: the pair pass asks for its pairs' lines ahead; sweep: it closes each particle once its pairs are done; both from {} particles on this machine)", crate::team::beyond_cache_from());
    if let Some(r) = ratio {
        let each: Vec<String> = r.by_round.iter().map(|x| format!("{x:.2}")).collect();
        println!("N = 8000 over N = 512000, round by round (the two seconds apart): {}; median {:.2} (the goal: at most 1.5)", each.join(" "), r.median_of_rounds);
        println!("N = 8000 over N = 512000 from each size's best round: {:.2}", r.best_rounds);
    }
    if let Some(p) = peak {
        println!("peak RSS of the process (VmHWM): {:.1} MiB", p as f64 / (1 << 20) as f64);
    }
    Ok(())
}

fn accuracy(req: &BenchRequest, json: bool) -> crate::Result<()> {
    let a = bench::accuracy(req.seed)?;
    if json {
        return print_json_with_provenance(&a, req);
    }
    let f = |v: Option<f64>, w: usize| match v {
        Some(x) => format!("{x:>w$.3e}"),
        None => format!("{:>w$}", "unstable"),
    };
    println!("sheared scene: {}", a.sheared_scene);
    println!(
        "{:>7} {:>11} {:>11} {:>11} {:>11} {:>10} {:>11} {:>11}  status",
        "dt", "e_n err", "t_c err", "E drift", "sigma", "sem", "sigma-s0", "atom-st/s"
    );
    for r in &a.rows {
        println!(
            "{:>7} {} {} {} {} {} {} {}  {}",
            r.dt,
            f(r.e_n_rel_error, 11),
            f(r.contact_time_rel_error, 11),
            f(r.energy_drift, 11),
            f(r.sigma_mean, 11),
            f(r.sigma_sem, 10),
            f(r.sigma_error, 11),
            f(r.atom_steps_per_s, 11),
            r.sheared_status
        );
    }
    if let (Some(s), Some(e)) = (a.sigma_extrapolated, a.sigma_extrapolated_sem) {
        println!("sigma(dt -> 0) = {s:.4e} +- {e:.1e} (Richardson, O(dt), from the two smallest dt)");
    }
    println!("e_n, t_c: head-on collision of unit disks vs exp(-pi), pi; E drift: max |dE|/E0 of a mu = 0, gamma = 0 gas (256 disks, T = 200)");
    Ok(())
}

/// `v` as JSON with the request it answers (the seed among it) and the git revision of the
/// binary, as every output of the project carries them, and the machine it ran on.
fn print_json_with_provenance<T: serde::Serialize>(v: &T, req: &BenchRequest) -> crate::Result<()> {
    let mut out = serde_json::to_value(v).map_err(|e| Error::Other(e.to_string()))?;
    if let Some(map) = out.as_object_mut() {
        map.insert("request".into(), serde_json::to_value(req).map_err(|e| Error::Other(e.to_string()))?);
        map.insert("git_revision".into(), crate::io::git_revision().into());
        map.insert("machine".into(), serde_json::to_value(crate::io::Machine::this()).map_err(|e| Error::Other(e.to_string()))?);
    }
    super::print_json(&out)
}

fn yes_no(b: bool) -> &'static str {
    if b { "yes" } else { "no" }
}

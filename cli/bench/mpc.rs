//! Section: the MPC step on reactor 2's LSTM with the shipped closed-loop scenario's control
//! section (Np = 50, Nc = 10 moves of two manipulated inputs, F20 and Q2), timed over a
//! closed-loop run of the two service cores in process (the controller's step as
//! `lifelong-mpc` runs it, one thread), beside the same problems solved again by a
//! general-purpose method to a tight tolerance: a derivative-free pattern search on the true
//! cost, every trial point feasible, to a step of 1e-10 (and the same Gauss-Newton solver with
//! a budget of 500 iterations and a tolerance of 1e-14, whichever ends lower is the reference
//! optimum). Then over Zenoh on loopback: `lifelong-sim --control external` and `lifelong-mpc`
//! as processes, the time from an io sample reaching the controller to its command's
//! publication, by the controller's clock.

use super::procs::{endpoint, free_port, peer_config, spawn_service, WorkDir};
use super::stats::{median_p99, print_table};
use super::Sizes;
use anyhow::{anyhow, bail, Context, Result};
use lifelong::control::{pattern_search, solve, MpcProblem, SolveStatus, SolverSettings};
use lifelong::experiment::closed_loop::ControlScenario;
use lifelong::messages::{decode, encode, ControllerMetrics};
use lifelong::model_file::ModelFile;
use lifelong::service::{LoopSimCore, MpcCore};
use lifelong::topics::{self, PlantId};
use serde::Serialize;
use services_common::session::{close, open};
use std::path::Path;
use std::time::{Duration, Instant};

const SCENARIO: &str = "scenarios/control/reactor2.toml";
const MODEL: &str = "models/lstm.json";
const PLANT: &str = "bench-mpc";
/// The pattern search's final step.
const REFERENCE_TOLERANCE: f64 = 1e-10;

/// One step's problem solved three ways.
#[derive(Debug, Clone, Serialize)]
pub struct MpcReferenceRow {
    /// Plant time of the step [s].
    pub t: f64,
    /// The controller's solve of it, again, from the same warm start [ms].
    pub mpc_ms: f64,
    pub mpc_iterations: u64,
    pub mpc_cost: f64,
    /// The pattern search [ms].
    pub reference_ms: f64,
    pub reference_cost: f64,
    /// Whether the pattern search reached its final step (else its budget of evaluations
    /// ended it).
    pub reference_converged: bool,
    /// Gauss-Newton run to 500 iterations and a tolerance of 1e-14.
    pub tight_cost: f64,
    /// (MPC cost − the lower reference cost) / the lower reference cost.
    pub relative_gap: f64,
}

/// The loop over Zenoh.
#[derive(Debug, Clone, Serialize)]
pub struct MpcZenohFigures {
    pub samples: u64,
    /// io sample arrival to command publication, by the controller's clock, over its last
    /// 1000 samples [ms].
    pub latency_ms_median: f64,
    pub latency_ms_p99: f64,
    /// Samples the simulator took with a held command (none came within its timeout).
    pub commands_missing: u64,
    pub commands_late: u64,
}

#[derive(Debug, Clone, Serialize)]
pub struct MpcFigures {
    pub horizon: u64,
    pub moves: u64,
    pub manipulated: u64,
    /// Closed-loop steps timed.
    pub steps: u64,
    /// The controller's step (state and disturbance estimates, solve, limits) [ms].
    pub step_ms_median: f64,
    pub step_ms_p99: f64,
    pub reference: Vec<MpcReferenceRow>,
    /// Median over the reference rows of the controller's solve [ms].
    pub mpc_solve_ms_median: f64,
    /// Median over the reference rows of the pattern search [ms].
    pub reference_ms_median: f64,
    /// reference_ms_median / mpc_solve_ms_median.
    pub time_ratio: f64,
    pub relative_gap_median: f64,
    pub relative_gap_max: f64,
    pub zenoh: MpcZenohFigures,
}

fn scenario(duration_s: f64) -> Result<ControlScenario> {
    let text = std::fs::read_to_string(SCENARIO)
        .context("the bench reads the shipped scenarios: run it from the repository")?;
    let mut s = ControlScenario::from_toml(&text).map_err(|e| anyhow!("{SCENARIO}: {e}"))?;
    s.plant.duration_s = duration_s;
    Ok(s)
}

pub fn run(sizes: &Sizes, bin_dir: &Path) -> Result<MpcFigures> {
    let (duration_s, every, evaluations) = sizes.mpc;
    let file = ModelFile::from_json(&std::fs::read_to_string(MODEL).context(MODEL)?).context(MODEL)?;
    let scenario = scenario(duration_s)?;
    eprintln!("MPC: {duration_s} s of {SCENARIO} in closed loop; every {every}th step solved again");
    let mut sim = LoopSimCore::new(&scenario);
    let mut mpc = MpcCore::new(&file, scenario.clone())?;
    let setup = mpc.controller().setup().clone();
    let mut steps = Vec::new();
    let mut reference = Vec::new();
    let tight = SolverSettings { max_iterations: 500, tolerance: 1e-14, ..setup_solver(&scenario) };
    while let Some((io, _)) = sim.next_sample() {
        let command = mpc.handle_io(&encode(&io)?).map_err(|r| anyhow!("{}: {}", r.reason, r.detail))?;
        steps.push(command.solve_ms);
        sim.command(&encode(&command)?).map_err(|r| anyhow!("{}: {}", r.reason, r.detail))?;
        if io.seq % every != every / 2 {
            continue;
        }
        let Some(p) = mpc.controller().last_problem() else { continue };
        let model = mpc.controller().model();
        let problem = MpcProblem::new(model, &setup, &p.x, &p.base, p.target.clone())?;
        let began = Instant::now();
        let ours = solve(&problem, &p.start, &setup_solver(&scenario));
        let mpc_ms = began.elapsed().as_secs_f64() * 1e3;
        let began = Instant::now();
        let pattern = pattern_search(&problem, &p.start, REFERENCE_TOLERANCE, evaluations);
        let reference_ms = began.elapsed().as_secs_f64() * 1e3;
        let deep = solve(&problem, &p.start, &tight);
        let best = pattern.cost.min(deep.cost);
        reference.push(MpcReferenceRow {
            t: io.t,
            mpc_ms,
            mpc_iterations: ours.iterations as u64,
            mpc_cost: ours.cost,
            reference_ms,
            reference_cost: pattern.cost,
            reference_converged: pattern.status == SolveStatus::Converged,
            tight_cost: deep.cost,
            relative_gap: (ours.cost - best) / best.abs().max(f64::MIN_POSITIVE),
        });
    }
    if reference.is_empty() {
        bail!("no step solved again");
    }
    let (step_ms_median, step_ms_p99) = median_p99(&steps);
    let col = |f: fn(&MpcReferenceRow) -> f64| reference.iter().map(f).collect::<Vec<f64>>();
    let (mpc_solve_ms_median, _) = median_p99(&col(|r| r.mpc_ms));
    let (reference_ms_median, _) = median_p99(&col(|r| r.reference_ms));
    let gaps = col(|r| r.relative_gap);
    let (relative_gap_median, _) = median_p99(&gaps);
    let relative_gap_max = gaps.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let zenoh = over_zenoh(sizes, bin_dir)?;
    let figures = MpcFigures {
        horizon: setup.horizon() as u64,
        moves: setup.moves() as u64,
        manipulated: setup.n_manipulated() as u64,
        steps: steps.len() as u64,
        step_ms_median,
        step_ms_p99,
        mpc_solve_ms_median,
        reference_ms_median,
        time_ratio: reference_ms_median / mpc_solve_ms_median.max(1e-9),
        relative_gap_median,
        relative_gap_max,
        reference,
        zenoh,
    };
    print(&figures);
    Ok(figures)
}

fn setup_solver(scenario: &ControlScenario) -> SolverSettings {
    scenario.control.solver.clone()
}

/// The loop over Zenoh, as fast as the controller answers.
fn over_zenoh(sizes: &Sizes, bin_dir: &Path) -> Result<MpcZenohFigures> {
    let runtime = tokio::runtime::Builder::new_multi_thread().enable_all().build()?;
    runtime.block_on(async {
        let work = WorkDir::new("mpc")?;
        let plant = PlantId::new(PLANT)?;
        let duration_s = sizes.mpc_zenoh_s;
        let samples = (duration_s * 10.0).round() as u64;
        eprintln!("MPC over Zenoh: {samples} samples in closed loop, as fast as the controller answers");
        let (sim_port, mpc_port) = (free_port()?, free_port()?);
        let s = |v: &str| v.to_string();
        let mut mpc = spawn_service(
            bin_dir,
            work.path(),
            "mpc",
            &[
                s("--model"),
                s(MODEL),
                s("--scenario"),
                s(SCENARIO),
                s("--plant"),
                plant.to_string(),
                s("--listen"),
                endpoint(mpc_port),
                s("--connect"),
                endpoint(sim_port),
                s("--latest-timeout"),
                s("0.2"),
                s("--metrics-interval"),
                s("0.2"),
            ],
        )?;
        let session = open(peer_config(mpc_port)?).await?;
        let metrics = session
            .declare_subscriber(topics::controller_metrics_key(&plant))
            .await
            .map_err(|e| anyhow!("metrics subscriber: {e}"))?;
        let loop_metrics = session
            .declare_subscriber(topics::loop_metrics_key(&plant))
            .await
            .map_err(|e| anyhow!("loop metrics subscriber: {e}"))?;
        let mut sim = spawn_service(
            bin_dir,
            work.path(),
            "sim",
            &[
                s("--control"),
                s("external"),
                s("--scenario"),
                s(SCENARIO),
                s("--plant"),
                plant.to_string(),
                s("--listen"),
                endpoint(sim_port),
                s("--speed"),
                s("0"),
                s("--duration"),
                duration_s.to_string(),
                s("--wait-for"),
                s("mpc"),
            ],
        )?;
        tokio::task::block_in_place(|| sim.wait_success(Duration::from_secs(120)))?;
        let deadline = tokio::time::Instant::now() + Duration::from_secs(10);
        let last = loop {
            let sample = tokio::time::timeout_at(deadline, metrics.recv_async())
                .await
                .map_err(|_| anyhow!("no controller metrics covering the run"))?
                .map_err(|e| anyhow!("metrics: {e}"))?;
            let m: ControllerMetrics = decode(&sample.payload().to_bytes())?;
            if m.last_seq == Some(samples - 1) {
                break m;
            }
        };
        let mut loop_last = None;
        while let Ok(Some(sample)) = loop_metrics.try_recv() {
            loop_last = decode::<lifelong::messages::LoopMetrics>(&sample.payload().to_bytes()).ok();
        }
        close(session).await;
        tokio::task::block_in_place(|| mpc.stop(Duration::from_secs(10)))?;
        Ok(MpcZenohFigures {
            samples,
            latency_ms_median: last.latency_ms_median.context("no latency in the metrics")?,
            latency_ms_p99: last.latency_ms_p99.context("no latency in the metrics")?,
            commands_missing: loop_last.as_ref().map_or(0, |m| m.commands_missing),
            commands_late: loop_last.as_ref().map_or(0, |m| m.commands_late),
        })
    })
}

fn print(f: &MpcFigures) {
    print_table(
        &format!(
            "MPC step (reactor 2 LSTM, Np = {}, Nc = {}, {} manipulated inputs, one thread)",
            f.horizon, f.moves, f.manipulated
        ),
        &["what", "steps", "median ms", "p99 ms"],
        &[vec![
            "closed-loop step (estimates, solve, limits)".into(),
            f.steps.to_string(),
            format!("{:.3}", f.step_ms_median),
            format!("{:.3}", f.step_ms_p99),
        ]],
    );
    let rows: Vec<Vec<String>> = f
        .reference
        .iter()
        .map(|r| {
            vec![
                format!("{:.1}", r.t),
                format!("{:.3}", r.mpc_ms),
                r.mpc_iterations.to_string(),
                format!("{:.6e}", r.mpc_cost),
                format!("{:.1}", r.reference_ms),
                format!("{:.6e}{}", r.reference_cost, if r.reference_converged { "" } else { " (budget)" }),
                format!("{:.6e}", r.tight_cost),
                format!("{:.2e}", r.relative_gap),
            ]
        })
        .collect();
    print_table(
        &format!(
            "MPC against a general-purpose solve of the same problems (pattern search to a step of 1e-10): {:.0} times the time, cost gap median {:.2e}, max {:.2e}",
            f.time_ratio, f.relative_gap_median, f.relative_gap_max
        ),
        &["t [s]", "MPC ms", "iterations", "MPC cost", "pattern search ms", "its cost", "GN 500 it. cost", "relative gap"],
        &rows,
    );
    print_table(
        "MPC over Zenoh on loopback (lifelong-sim --control external and lifelong-mpc)",
        &["samples", "io to command median ms", "p99 ms", "commands missing", "late"],
        &[vec![
            f.zenoh.samples.to_string(),
            format!("{:.3}", f.zenoh.latency_ms_median),
            format!("{:.3}", f.zenoh.latency_ms_p99),
            f.zenoh.commands_missing.to_string(),
            f.zenoh.commands_late.to_string(),
        ]],
    );
}

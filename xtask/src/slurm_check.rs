//! `cargo xtask slurm-check`: runs `deploy/slurm/sweep.sbatch` as a real Slurm array job on a
//! single-node cluster on this machine, merges the shards and checks that the merged result
//! equals the unsharded run. Not part of CI (it needs root and Debian's packages:
//! `apt-get install slurm-wlm munge`).
//!
//! It writes a private `slurm.conf` (one node, this host, `SLURM_CONF` points at it), starts
//! `munged`, `slurmctld` and `slurmd`, submits the array with `sbatch --wait`, reads each
//! shard's time from its log, stops the daemons it started and writes
//! `results/slurm-check/metrics.json`.

use crate::results::{Results, display_path, workspace_root};
use crate::sweep::{Shard, read_shards, write_shard};
use anyhow::{Context, Result, bail};
use serde_json::json;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Options of `cargo xtask slurm-check`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Array size (shards).
    #[arg(long, default_value_t = 4)]
    shards: u64,
    /// The sweep: rrt-eval or planner-table.
    #[arg(long, default_value = "rrt-eval")]
    task: String,
    /// Options of the sweep, passed to every shard and to the unsharded run.
    #[arg(
        long,
        default_value = "--seeds 8 --stream-seeds 4 --stream-steps 400 --no-timings",
        allow_hyphen_values = true
    )]
    sweep_args: String,
    /// Seconds the array may run: its Slurm time limit (`sbatch --time`), at which Slurm ends
    /// its jobs and the wait for them returns.
    #[arg(long, default_value_t = 900)]
    timeout: u64,
}

fn which(name: &str) -> Option<PathBuf> {
    std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .chain(["/usr/sbin".into(), "/sbin".into()])
            .map(|d| d.join(name))
            .find(|p| p.is_file())
    })
}

fn run_cmd(cmd: &mut Command) -> Result<String> {
    let out = cmd
        .output()
        .with_context(|| format!("cannot start {cmd:?}"))?;
    if !out.status.success() {
        bail!(
            "{cmd:?} failed ({}): {}",
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    Ok(String::from_utf8_lossy(&out.stdout).trim().to_string())
}

/// The daemons this task started, stopped on drop (by their own pid files only).
struct Daemons {
    pid_files: Vec<PathBuf>,
}

impl Drop for Daemons {
    fn drop(&mut self) {
        for f in self.pid_files.iter().rev() {
            if let Some(pid) = std::fs::read_to_string(f)
                .ok()
                .and_then(|s| s.trim().parse::<u32>().ok())
            {
                let _ = Command::new("kill").arg(pid.to_string()).status();
            }
        }
    }
}

fn slurm_conf(dir: &Path, host: &str, cpus: usize) -> String {
    let d = dir.display();
    format!(
        "# written by cargo xtask slurm-check: one node, this host\n\
         ClusterName=cpnav\nSlurmctldHost={host}\nSlurmUser=root\nSlurmdUser=root\n\
         AuthType=auth/munge\nCredType=cred/munge\nMpiDefault=none\n\
         ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\n\
         SelectType=select/cons_tres\nSelectTypeParameters=CR_Core\n\
         SchedulerType=sched/backfill\nReturnToService=2\n\
         JobAcctGatherType=jobacct_gather/none\nAccountingStorageType=accounting_storage/none\n\
         SlurmctldPort=46817\nSlurmdPort=46818\n\
         StateSaveLocation={d}/state\nSlurmdSpoolDir={d}/spool\n\
         SlurmctldPidFile={d}/slurmctld.pid\nSlurmdPidFile={d}/slurmd.pid\n\
         SlurmctldLogFile={d}/slurmctld.log\nSlurmdLogFile={d}/slurmd.log\n\
         NodeName={host} NodeAddr=127.0.0.1 CPUs={cpus} State=UNKNOWN\n\
         PartitionName=cpnav Nodes={host} Default=YES MaxTime=INFINITE State=UP\n"
    )
}

/// Runs the check.
pub fn run(args: Args) -> Result<()> {
    for tool in ["munged", "slurmctld", "slurmd", "sbatch", "sinfo"] {
        if which(tool).is_none() {
            bail!("{tool} is missing: apt-get install slurm-wlm munge (Debian), then rerun");
        }
    }
    if args.shards == 0 {
        bail!("--shards must be at least 1");
    }
    let mut results = Results::create("slurm-check", None)?;
    let work = results.dir().join("cluster");
    let _ = std::fs::remove_dir_all(&work);
    for sub in ["state", "spool", "munge", "shards", "logs"] {
        std::fs::create_dir_all(work.join(sub))?;
    }
    let host = run_cmd(Command::new("hostname").arg("-s"))?;
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    let conf = work.join("slurm.conf");
    std::fs::write(&conf, slurm_conf(&work, &host, cpus))?;
    let mut daemons = Daemons {
        pid_files: Vec::new(),
    };
    // munge: our own socket and pid file, the system key
    let socket = work.join("munge/munge.socket");
    let munge_pid = work.join("munge/munged.pid");
    run_cmd(Command::new(which("munged").expect("checked")).args([
        "--force",
        "--socket",
        &socket.display().to_string(),
        "--pid-file",
        &munge_pid.display().to_string(),
        "--log-file",
        &work.join("munge/munged.log").display().to_string(),
        "--seed-file",
        &work.join("munge/munged.seed").display().to_string(),
    ]))
    .context("starting munged")?;
    daemons.pid_files.push(munge_pid);
    // slurm finds munge's socket through the auth plugin's option
    let mut conf_text = std::fs::read_to_string(&conf)?;
    conf_text.push_str(&format!("AuthInfo=socket={}\n", socket.display()));
    std::fs::write(&conf, conf_text)?;
    let env = [("SLURM_CONF", conf.display().to_string())];
    run_cmd(
        Command::new(which("slurmctld").expect("checked"))
            .args(["-f", &conf.display().to_string(), "-i"])
            .envs(env.clone()),
    )
    .context("starting slurmctld")?;
    daemons.pid_files.push(work.join("slurmctld.pid"));
    std::thread::sleep(std::time::Duration::from_secs(2));
    run_cmd(
        Command::new(which("slurmd").expect("checked"))
            .args(["-f", &conf.display().to_string(), "-N", &host])
            .envs(env.clone()),
    )
    .context("starting slurmd")?;
    daemons.pid_files.push(work.join("slurmd.pid"));
    // wait for the node
    let mut idle = false;
    for _ in 0..30 {
        std::thread::sleep(std::time::Duration::from_secs(1));
        let state = run_cmd(
            Command::new("sinfo")
                .args(["-h", "-o", "%T"])
                .envs(env.clone()),
        )
        .unwrap_or_default();
        if state.contains("idle") {
            idle = true;
            break;
        }
    }
    if !idle {
        bail!(
            "the Slurm node did not come up (logs in {})",
            display_path(&work)
        );
    }
    let xtask = std::env::current_exe()?;
    let shards_dir = work.join("shards");
    let started = std::time::Instant::now();
    let submit = run_cmd(
        Command::new("sbatch")
            .args([
                "--parsable",
                "--wait",
                // whole minutes, at least one (the option was read by nothing before)
                &format!("--time={}", args.timeout.div_ceil(60).max(1)),
                &format!("--array=0-{}", args.shards - 1),
                &format!("--output={}/shard-%a.out", work.join("logs").display()),
                "deploy/slurm/sweep.sbatch",
            ])
            .current_dir(workspace_root())
            .envs(env.clone())
            .env("CPNAV_XTASK", xtask.display().to_string())
            .env("CPNAV_TASK", &args.task)
            .env("CPNAV_OUT", shards_dir.display().to_string())
            .env("CPNAV_ARGS", &args.sweep_args),
    );
    let array_s = started.elapsed().as_secs_f64();
    let job = submit.with_context(|| format!("sbatch (logs in {})", display_path(&work)))?;
    // per-shard times from the logs
    let mut shard_times = Vec::new();
    for i in 0..args.shards {
        let log =
            std::fs::read_to_string(work.join(format!("logs/shard-{i}.out"))).unwrap_or_default();
        let secs = log
            .lines()
            .find_map(|l| l.strip_prefix("cpnav-shard "))
            .and_then(|l| l.split_whitespace().last())
            .and_then(|s| s.parse::<f64>().ok());
        shard_times.push(json!({"shard": i, "seconds": secs}));
    }
    drop(daemons);
    // merge, and the unsharded run for comparison
    let merged = read_shards(std::slice::from_ref(&shards_dir))?;
    let whole_dir = work.join("unsharded");
    let t0 = std::time::Instant::now();
    let sweep_args: Vec<&str> = args.sweep_args.split_whitespace().collect();
    let status = Command::new(&xtask)
        .arg(&args.task)
        .args(&sweep_args)
        .args(["--shard", "0/1", "--out", &whole_dir.display().to_string()])
        .status()?;
    if !status.success() {
        bail!("the unsharded run failed ({status})");
    }
    let unsharded_s = t0.elapsed().as_secs_f64();
    let whole = read_shards(&[whole_dir.join(Shard::ALL.file_name())])?;
    let (a, b) = match args.task.as_str() {
        "rrt-eval" => (
            crate::rrt_eval::summary(&merged)?,
            crate::rrt_eval::summary(&whole)?,
        ),
        "planner-table" => (
            json!(crate::planner_table::summary(&merged)?),
            json!(crate::planner_table::summary(&whole)?),
        ),
        other => bail!("slurm-check: unknown sweep {other:?}"),
    };
    let identical = a == b;
    // keep the merged shards as one file next to the metrics
    let all = results.file("merged.jsonl");
    write_shard(
        &all,
        &merged.task,
        &merged.parameters,
        Shard::ALL,
        &merged.records,
    )?;
    results.write_json("merged-summary.json", &a)?;
    results.finish(
        None,
        json!({"task": args.task, "shards": args.shards, "sweep_args": args.sweep_args,
               "slurm": run_cmd(Command::new("sbatch").arg("--version").envs(env.clone())).unwrap_or_default(),
               "node_cpus": cpus, "job": job}),
        json!({"time": "s"}),
        json!({"identical_to_unsharded": identical, "array_wall_s": array_s,
               "unsharded_wall_s": unsharded_s, "shard_times": shard_times,
               "records": merged.records.len()}),
    )?;
    eprintln!(
        "slurm-check: job {job}, {} shards in {array_s:.1} s (unsharded {unsharded_s:.1} s), merged == unsharded: {identical}",
        args.shards
    );
    if !identical {
        bail!("the merged shards differ from the unsharded run");
    }
    Ok(())
}

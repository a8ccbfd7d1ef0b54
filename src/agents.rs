//! `enclose agents --ids 3..7`: a batch of agent processes on this machine, for a run whose
//! world is elsewhere. Each is a real `enclose-agent`; they wait for the world (they may be
//! started before it) and leave with it.

use std::path::PathBuf;
use std::process::Command;

use anyhow::{bail, Context, Result};
use enclose_core::config::default_run_dir;
use enclose_core::exit::{Exit, Usage};
use enclose_node::session::ZenohArgs;

use crate::children::{Children, Event};

/// Arguments of `enclose agents`.
#[derive(Debug, clap::Args)]
pub struct AgentsArgs {
    /// Agent ids: `3..7` (3 to 7), `0,2,5`, or a mix (`0..2,6`).
    #[arg(long)]
    pub ids: String,
    /// Swarm name of the run.
    #[arg(long, env = "ENCLOSE_SWARM", default_value = "default")]
    pub swarm: String,
    /// Folder for one log per agent [default: runs/agents-<swarm>-<UTC time>/, said at
    /// start].
    #[arg(long, value_name = "DIR")]
    pub logs: Option<PathBuf>,
    /// Agents per process: with K > 1, each `enclose-agent` hosts K agents
    /// (`--id a,b,..`), each with its own Zenoh session and keys; fewer processes and less
    /// CPU per tick (BENCHMARKS.md), but a crash takes the whole host down.
    #[arg(long, value_name = "K", default_value_t = 1, value_parser = clap::value_parser!(u16).range(1..))]
    pub per_process: u16,
    /// How long each agent waits for the world at start, s.
    #[arg(long, value_name = "SECS", default_value_t = 60.0, value_parser = enclose_core::args::positive_secs)]
    pub wait_world: f64,
    /// Zenoh session settings, passed to every agent.
    #[command(flatten)]
    pub zenoh: ZenohArgs,
}

/// `3..7`, `0,2,5`, `0..2,6` into ids (ranges inclusive), sorted, without repeats.
pub fn parse_ids(text: &str) -> Result<Vec<usize>, String> {
    let mut ids = Vec::new();
    for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let num = |s: &str| {
            s.trim()
                .parse::<usize>()
                .map_err(|_| format!("`{s}` in --ids is not an agent id"))
        };
        match part.split_once("..") {
            Some((a, b)) => {
                let (a, b) = (num(a)?, num(b)?);
                if b < a {
                    return Err(format!("`{part}` in --ids is an empty range"));
                }
                ids.extend(a..=b);
            }
            None => ids.push(num(part)?),
        }
    }
    ids.sort_unstable();
    ids.dedup();
    if ids.is_empty() {
        return Err("--ids names no agent: give e.g. `0..3` or `1,4`".into());
    }
    Ok(ids)
}

fn forward(cmd: &mut Command, z: &ZenohArgs) {
    if let Some(m) = &z.mode {
        cmd.args(["--mode", m]);
    }
    for c in &z.connect {
        cmd.args(["--connect", c]);
    }
    for l in &z.listen {
        cmd.args(["--listen", l]);
    }
    if let Some(f) = &z.zenoh_config {
        cmd.arg("--zenoh-config").arg(f);
    }
    if z.multicast_scouting {
        cmd.arg("--multicast-scouting");
    }
    if z.lowlatency {
        cmd.arg("--lowlatency");
    }
}

/// Start the agents and wait for them: whether every one ended well.
pub fn run(args: &AgentsArgs) -> Result<bool> {
    let ids = parse_ids(&args.ids).map_err(Usage)?;
    batch(args, &ids)
}

fn batch(args: &AgentsArgs, ids: &[usize]) -> Result<bool> {
    let me = std::env::current_exe().context("locating the enclose executable")?;
    let agent = me.with_file_name("enclose-agent");
    if !agent.exists() {
        bail!("{} not found next to {}", agent.display(), me.display());
    }
    let logs = args.logs.clone().unwrap_or_else(|| {
        default_run_dir(
            &format!("agents-{}", args.swarm),
            std::time::SystemTime::now(),
        )
    });
    std::fs::create_dir_all(&logs).with_context(|| format!("creating {}", logs.display()))?;
    let mut children = Children::new()?;
    for host in ids.chunks(usize::from(args.per_process)) {
        let list: Vec<String> = host.iter().map(usize::to_string).collect();
        let name = format!("agent-{}", list.join("-"));
        let mut c = Command::new(&agent);
        c.args(["--id", &list.join(","), "--swarm", &args.swarm])
            .args(["--wait-world", &args.wait_world.to_string()]);
        forward(&mut c, &args.zenoh);
        children.spawn(&name, c, &logs.join(format!("{name}.log")), false)?;
    }
    tracing::info!(
        "started agents {ids:?} of swarm {}; logs in {}",
        args.swarm,
        logs.display()
    );
    let mut all_well = true;
    while !children.alive().is_empty() {
        match children.next(None) {
            Some(Event::Exited { name, code, signal }) => {
                if Exit::of_code(code) != Some(Exit::Success) {
                    all_well = false;
                    tracing::warn!("{name} ended with {code:?} (signal {signal:?})");
                }
            }
            Some(Event::Interrupt) => {
                let _ = children.stop_all(std::time::Duration::from_secs(3), &mut |_| {});
                return Ok(false);
            }
            Some(_) => {}
            None => break,
        }
    }
    Ok(all_well)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_are_ranges_and_lists() {
        assert_eq!(parse_ids("3..7").unwrap(), vec![3, 4, 5, 6, 7]);
        assert_eq!(parse_ids("0, 2,5").unwrap(), vec![0, 2, 5]);
        assert_eq!(parse_ids("0..2,6,1").unwrap(), vec![0, 1, 2, 6]);
        assert!(parse_ids("7..3").unwrap_err().contains("empty range"));
        assert!(parse_ids("a").unwrap_err().contains("`a`"));
        assert!(parse_ids("").is_err());
    }
}

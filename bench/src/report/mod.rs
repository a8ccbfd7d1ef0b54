//! The tables: one row per measurement, printed as markdown and written as
//! `<date>[-label].md` and `.csv` with a description of the machine.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

mod machine;
mod row;

pub use row::Row;

use crate::scenario::KindStats;
use machine::{humantime_stamp, machine};

/// Every row of a suite, with what the run was.
pub struct Report {
    rows: Vec<Row>,
    quick: bool,
    label: Option<String>,
    agent_runtime: Option<String>,
    world_runtime: Option<String>,
    machine: Vec<(String, String)>,
    nproc: f64,
    stamp: String,
}

fn us(v: f64) -> String {
    if v >= 10_000.0 {
        format!("{:.1} ms", v / 1000.0)
    } else {
        format!("{v:.0} µs")
    }
}

fn opt<T>(v: Option<T>, f: impl Fn(T) -> String) -> String {
    v.map(f).unwrap_or_else(|| "-".into())
}

impl Report {
    /// An empty report; the machine is described now.
    pub fn new(
        quick: bool,
        label: Option<String>,
        agent_runtime: &Option<String>,
        world_runtime: &Option<String>,
    ) -> Self {
        let stamp = humantime_stamp();
        Self {
            rows: Vec::new(),
            quick,
            label,
            agent_runtime: agent_runtime.clone(),
            world_runtime: world_runtime.clone(),
            machine: machine(),
            nproc: std::thread::available_parallelism().map_or(1.0, |n| n.get() as f64),
            stamp,
        }
    }

    /// Add a row (and log it).
    pub fn push(&mut self, row: Row) {
        tracing::info!(
            section = row.section,
            topology = row.topology.name(),
            agent = row.agent,
            n = row.n,
            p50_us = row.time_us.map(|d| d.p50),
            p99_us = row.time_us.map(|d| d.p99),
            ratio = row.ratio(),
            late = row.late.0,
            "measured"
        );
        self.rows.push(row);
    }

    fn section(&self, name: &str) -> impl Iterator<Item = &Row> {
        let name = name.to_string();
        self.rows.iter().filter(move |r| r.section == name)
    }

    /// The whole report as markdown.
    pub fn markdown(&self) -> String {
        let mut s = String::new();
        self.heading(&mut s);
        self.floor_and_lockstep(&mut s);
        self.realtime_and_topology(&mut s);
        self.processes(&mut s);
        s
    }

    /// The run's stamp, the machine and the Zenoh runtimes.
    fn heading(&self, s: &mut String) {
        let _ = writeln!(
            s,
            "## enclose-bench {}{}{}\n",
            self.stamp,
            if self.quick { " (quick)" } else { "" },
            self.label
                .as_ref()
                .map(|l| format!(" — {l}"))
                .unwrap_or_default()
        );
        for (k, v) in &self.machine {
            let _ = writeln!(s, "- {k}: {v}");
        }
        if let Some(r) = &self.agent_runtime {
            let _ = writeln!(s, "- agents' ZENOH_RUNTIME: `{r}`");
        }
        if let Some(r) = &self.world_runtime {
            let _ = writeln!(s, "- world's ZENOH_RUNTIME: `{r}`");
        }
    }

    /// The floor's table and the lockstep runs'.
    fn floor_and_lockstep(&self, s: &mut String) {
        table(
            s,
            "Floor: Zenoh round trip, two processes, 64 B",
            &["topology", "round trips", "p50", "p99", "max", "load"],
            self.section("floor").map(|r| {
                vec![
                    r.topology.name().into(),
                    r.ticks.to_string(),
                    p50(r),
                    p99(r),
                    max(r),
                    load(r),
                ]
            }),
        );
        table(
            s,
            "Lockstep (peer-to-peer tcp): tick time = gap between consecutive states",
            &[
                "agents",
                "transport",
                "ticks",
                "ticks/s",
                "tick p50",
                "p99",
                "max",
                "p50 / floor p50",
                "CPU per tick (all processes)",
                "CPU per tick / nproc",
                "missed",
                "verdict",
                "load",
            ],
            self.section("lockstep").map(|r| {
                vec![
                    r.n.to_string(),
                    transport(r),
                    r.ticks.to_string(),
                    format!("{:.0}", r.ticks_per_sec),
                    p50(r),
                    p99(r),
                    max(r),
                    ratio(r),
                    opt(r.cpu_per_tick_us, us),
                    opt(r.cpu_per_tick_us, |c| us(c / self.nproc)),
                    r.late.0.to_string(),
                    r.verdict.into(),
                    load(r),
                ]
            }),
        );
    }

    /// The realtime runs' table and the topologies'.
    fn realtime_and_topology(&self, s: &mut String) {
        table(
            s,
            "Realtime (peer-to-peer tcp): observation-to-command latency, missed deadlines",
            &[
                "agent",
                "rate",
                "agents",
                "transport",
                "ticks",
                "achieved Hz",
                "latency p50",
                "p99",
                "max",
                "missed deadlines",
                "world overruns",
                "CPU per tick (all processes)",
                "verdict",
                "load",
            ],
            self.section("realtime").map(|r| {
                vec![
                    r.agent.into(),
                    format!("{:.0} Hz", r.rate_hz.unwrap_or(0.0)),
                    r.n.to_string(),
                    transport(r),
                    r.ticks.to_string(),
                    format!("{:.1}", r.ticks_per_sec),
                    p50(r),
                    p99(r),
                    max(r),
                    format!("{} of {} ({:.3} %)", r.late.0, r.late.1, r.late_pct()),
                    r.overruns.to_string(),
                    opt(r.cpu_per_tick_us, us),
                    r.verdict.into(),
                    load(r),
                ]
            }),
        );
        table(
            s,
            "Topologies: lockstep against each one's own floor",
            &[
                "topology",
                "agents",
                "floor p50",
                "tick p50",
                "tick p99",
                "ticks/s",
                "p50 / floor p50",
                "CPU per tick (all processes)",
                "load",
            ],
            self.section("topology").map(|r| {
                vec![
                    r.topology.name().into(),
                    r.n.to_string(),
                    opt(r.floor_p50_us, us),
                    p50(r),
                    p99(r),
                    format!("{:.0}", r.ticks_per_sec),
                    ratio(r),
                    opt(r.cpu_per_tick_us, us),
                    load(r),
                ]
            }),
        );
    }

    /// Every run's processes: RSS, threads, CPU share.
    fn processes(&self, s: &mut String) {
        let k = |k: KindStats| format!("{:.1} MiB / {} / {:.2}", k.rss_mib, k.threads, k.cpu_share);
        table(
            s,
            "Processes: peak RSS (VmHWM), most threads, CPU share of lifetime (1.0 = one core)",
            &[
                "run",
                "agents",
                "world RSS / threads / CPU",
                "agent RSS / threads / CPU (max, max, mean)",
                "monitor RSS / threads / CPU",
            ],
            self.rows.iter().filter_map(|r| {
                let [w, a, m] = r.procs?;
                let what = match r.rate_hz {
                    Some(hz) => format!("{} {} {:.0} Hz {}", r.section, r.agent, hz, transport(r)),
                    None => format!("{} {}", r.section, r.topology.name()),
                };
                Some(vec![what, r.n.to_string(), k(w), k(a), k(m)])
            }),
        );
    }

    /// Every row as CSV.
    pub fn csv(&self) -> String {
        let mut s = String::from(
            "section,topology,agent,n,rate_hz,ticks,ticks_per_sec,count,p50_us,p99_us,max_us,mean_us,floor_p50_us,ratio_p50,cpu_per_tick_us,late,slots,overruns,verdict,load,world_rss_mib,world_threads,world_cpu,agent_rss_mib,agent_threads,agent_cpu,monitor_rss_mib,monitor_threads,monitor_cpu\n",
        );
        let f = |v: Option<f64>| v.map(|x| format!("{x:.3}")).unwrap_or_default();
        for r in &self.rows {
            let d = r.time_us;
            let _ = write!(
                s,
                "{},{},{},{},{},{},{:.3},{},{},{},{},{},{},{},{},{},{},{},{},{:.2}",
                r.section,
                r.topology.name(),
                r.agent,
                r.n,
                f(r.rate_hz),
                r.ticks,
                r.ticks_per_sec,
                d.map(|d| d.count).unwrap_or(0),
                f(d.map(|d| d.p50)),
                f(d.map(|d| d.p99)),
                f(d.map(|d| d.max)),
                f(d.map(|d| d.mean)),
                f(r.floor_p50_us),
                f(r.ratio()),
                f(r.cpu_per_tick_us),
                r.late.0,
                r.late.1,
                r.overruns,
                r.verdict,
                r.load
            );
            match r.procs {
                Some(ps) => {
                    for k in ps {
                        let _ = write!(s, ",{:.2},{},{:.3}", k.rss_mib, k.threads, k.cpu_share);
                    }
                }
                None => s.push_str(",,,,,,,,,"),
            }
            s.push('\n');
        }
        s
    }

    /// Write `<date>[-quick][-label].md` and `.csv` into `dir`.
    pub fn write(&self, dir: &Path) -> Result<(PathBuf, PathBuf)> {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let mut stem = self.stamp[..10].to_string();
        if self.quick {
            stem.push_str("-quick");
        }
        if let Some(l) = &self.label {
            stem.push('-');
            stem.push_str(l);
        }
        let md = dir.join(format!("{stem}.md"));
        let csv = dir.join(format!("{stem}.csv"));
        std::fs::write(&md, self.markdown())
            .with_context(|| format!("writing {}", md.display()))?;
        std::fs::write(&csv, self.csv()).with_context(|| format!("writing {}", csv.display()))?;
        Ok((md, csv))
    }
}

/// A markdown table under a heading; nothing when there are no rows.
/// A row's p50, p99 and max time, its ratio to the floor, the load it was measured at.
/// Zenoh's transport of the row: `default` or `lowlatency` (`enclose-bench --lowlatency`).
fn transport(r: &Row) -> String {
    if r.topology.lowlatency() {
        "lowlatency"
    } else {
        "default"
    }
    .into()
}

fn p50(r: &Row) -> String {
    opt(r.time_us, |d| us(d.p50))
}
fn p99(r: &Row) -> String {
    opt(r.time_us, |d| us(d.p99))
}
fn max(r: &Row) -> String {
    opt(r.time_us, |d| us(d.max))
}
fn ratio(r: &Row) -> String {
    opt(r.ratio(), |x| format!("{x:.2}x"))
}
fn load(r: &Row) -> String {
    format!("{:.1}", r.load)
}

fn table(out: &mut String, title: &str, headers: &[&str], rows: impl Iterator<Item = Vec<String>>) {
    let rows: Vec<Vec<String>> = rows.collect();
    if rows.is_empty() {
        return;
    }
    let _ = writeln!(out, "\n### {title}\n");
    let _ = writeln!(out, "| {} |", headers.join(" | "));
    let _ = writeln!(out, "|{}", "---|".repeat(headers.len()));
    for r in rows {
        let _ = writeln!(out, "| {} |", r.join(" | "));
    }
}

//! The terminal view of a run (`enclose watch`, `enclose run --tui`): it follows the
//! monitor's JSON status on `enclose/<swarm>/monitor/status` like any other Zenoh client
//! would, and draws per invariant its current error, margin and verdict, the swarm's tick
//! rate, the declared faults and per-agent health. Press `q` (or Ctrl-C) to leave.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::time::Duration;

use anyhow::{Context, Result};
use enclose_core::keys::Keys;
use enclose_core::session::{DefaultRole, ZenohArgs};
use ratatui::crossterm::event::{self, Event as TermEvent, KeyCode, KeyModifiers};
use ratatui::layout::{Constraint, Layout};
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph, Row, Table};
use ratatui::Frame;
use serde_json::Value;
use zenoh::Wait;

/// Arguments of `enclose watch`.
#[derive(Debug, clap::Args)]
pub struct WatchArgs {
    /// Swarm name of the run to watch.
    #[arg(long, env = "ENCLOSE_SWARM", default_value = "default")]
    pub swarm: String,
    /// Zenoh session settings.
    #[command(flatten)]
    pub zenoh: ZenohArgs,
}

fn num(v: &Value) -> String {
    match v.as_f64() {
        Some(0.0) => "0".into(),
        Some(x) if x.is_infinite() => if x > 0.0 { "inf" } else { "-inf" }.into(),
        Some(x) => format!("{x:.3e}"),
        None => "-".into(),
    }
}

fn verdict_style(status: &str) -> Style {
    match status {
        "holds" => Style::default().fg(Color::Green),
        "violated" => Style::default().fg(Color::Red).add_modifier(Modifier::BOLD),
        _ => Style::default().fg(Color::Yellow),
    }
}

/// Draw one status (as published by the monitor) into `frame`.
pub fn render(frame: &mut Frame, status: &Value) {
    let [top, inv, lower] = Layout::vertical([
        Constraint::Length(4),
        Constraint::Min(8),
        Constraint::Min(6),
    ])
    .areas(frame.area());
    let [faults_area, agents_area] =
        Layout::horizontal([Constraint::Percentage(40), Constraint::Percentage(60)]).areas(lower);

    let all_hold = status["all_hold"].as_bool().unwrap_or(false);
    let complete = status["complete"].as_bool().unwrap_or(false);
    let head = vec![
        Line::from(vec![
            Span::raw(format!(
                "tick {}/{}  t {} s  {:.0} ticks/s  ",
                status["tick"]
                    .as_u64()
                    .map_or("-".into(), |t| t.to_string()),
                status["steps"],
                status["t"]
                    .as_f64()
                    .map_or("-".into(), |t| format!("{t:.2}")),
                status["ticks_per_sec"].as_f64().unwrap_or(0.0)
            )),
            Span::styled(
                match (complete, all_hold) {
                    (true, true) => "COMPLETE, every invariant holds",
                    (true, false) => "COMPLETE, an invariant was violated",
                    (false, true) => "running, no violation so far",
                    (false, false) => "running, an invariant was violated",
                },
                verdict_style(if all_hold { "holds" } else { "violated" }),
            ),
        ]),
        Line::from(format!(
            "s_o {}  alpha_o {}  gamma_minus {}  centroid-target {}",
            num(&status["s_o"]),
            num(&status["alpha_o"]),
            num(&status["gamma_minus"]),
            num(&status["centroid_distance"])
        )),
    ];
    frame.render_widget(
        Paragraph::new(head).block(Block::bordered().title(format!(
            " enclose: swarm {} ",
            status["swarm"].as_str().unwrap_or("?")
        ))),
        top,
    );

    let rows: Vec<Row> = status["invariants"]
        .as_array()
        .map(|a| a.as_slice())
        .unwrap_or_default()
        .iter()
        .map(|i| {
            let st = i["status"].as_str().unwrap_or("?");
            Row::new(vec![
                i["name"].as_str().unwrap_or("?").to_string(),
                st.to_string(),
                num(&i["current"]),
                num(&i["measured"]),
                num(&i["tolerance"]),
                num(&i["min_margin"]),
                i["first_violation_tick"]
                    .as_u64()
                    .map_or("-".into(), |t| t.to_string()),
            ])
            .style(verdict_style(st))
        })
        .collect();
    frame.render_widget(
        Table::new(
            rows,
            [
                Constraint::Length(18),
                Constraint::Length(9),
                Constraint::Length(11),
                Constraint::Length(11),
                Constraint::Length(11),
                Constraint::Length(11),
                Constraint::Length(10),
            ],
        )
        .header(
            Row::new(vec![
                "invariant",
                "verdict",
                "current",
                "worst",
                "tolerance",
                "min margin",
                "violated",
            ])
            .style(Style::default().add_modifier(Modifier::BOLD)),
        )
        .block(Block::bordered().title(" invariants ")),
        inv,
    );

    let faults: Vec<Row> = status["faults"]
        .as_array()
        .map(|a| a.as_slice())
        .unwrap_or_default()
        .iter()
        .map(|f| {
            let active = f["active"].as_bool().unwrap_or(false);
            Row::new(vec![
                format!("{}", f["index"]),
                f["kind"].as_str().unwrap_or("?").to_string(),
                if active { "ACTIVE" } else { "" }.to_string(),
                f["reconvergence_secs"]
                    .as_f64()
                    .map_or("-".into(), |t| format!("{t:.2} s")),
            ])
            .style(if active {
                Style::default().fg(Color::Yellow)
            } else {
                Style::default()
            })
        })
        .collect();
    frame.render_widget(
        Table::new(
            faults,
            [
                Constraint::Length(3),
                Constraint::Length(14),
                Constraint::Length(7),
                Constraint::Length(10),
            ],
        )
        .header(Row::new(vec!["#", "fault", "", "re-conv."]))
        .block(Block::bordered().title(" declared faults ")),
        faults_area,
    );

    let agents: Vec<Row> = status["agents"]
        .as_array()
        .map(|a| a.as_slice())
        .unwrap_or_default()
        .iter()
        .map(|a| {
            let alive = a["alive"].as_bool();
            Row::new(vec![
                format!("{}", a["id"]),
                match alive {
                    Some(true) => "alive",
                    Some(false) => "GONE",
                    None => "?",
                }
                .to_string(),
                format!("{}", a["missed_commands"]),
                format!("{}", a["rejected_observations"]),
                format!("{}", a["max_command_age"]),
                format!("{}", a["telemetry"]),
            ])
            .style(if alive == Some(false) {
                Style::default().fg(Color::Red)
            } else {
                Style::default()
            })
        })
        .collect();
    frame.render_widget(
        Table::new(
            agents,
            [
                Constraint::Length(4),
                Constraint::Length(6),
                Constraint::Length(8),
                Constraint::Length(9),
                Constraint::Length(8),
                Constraint::Length(10),
            ],
        )
        .header(Row::new(vec![
            "id",
            "",
            "missed",
            "rejected",
            "max age",
            "telemetry",
        ]))
        .block(Block::bordered().title(" agents (q to leave) ")),
        agents_area,
    );
}

/// Statuses of swarm `swarm`, newest last, from a session of our own.
pub fn follow(zenoh: &ZenohArgs, swarm: &str) -> Result<(zenoh::Session, Receiver<Value>)> {
    let keys = Keys::new(swarm)?;
    let session = zenoh
        .open(DefaultRole::Connector, Duration::from_secs(30))
        .context("opening a Zenoh session to watch the run")?;
    let (tx, rx) = mpsc::channel();
    // A background subscriber: it lives as long as the session.
    session
        .declare_subscriber(keys.monitor_status())
        .callback(move |s| {
            if let Ok(v) = serde_json::from_slice::<Value>(&s.payload().to_bytes()) {
                let _ = tx.send(v);
            }
        })
        .background()
        .wait()
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok((session, rx))
}

/// Draw statuses from `statuses` until the run is complete, `stop` is set, or the user
/// presses `q` or Ctrl-C. Returns whether the user asked to leave early.
pub fn show(statuses: &Receiver<Value>, stop: &AtomicBool) -> Result<bool> {
    let mut terminal = ratatui::init();
    let result = (|| -> Result<bool> {
        let mut last = serde_json::json!({"swarm": "waiting for the monitor's status..."});
        while !stop.load(Ordering::Relaxed) {
            terminal.draw(|f| render(f, &last))?;
            if event::poll(Duration::from_millis(50))? {
                if let TermEvent::Key(k) = event::read()? {
                    let ctrl_c =
                        k.code == KeyCode::Char('c') && k.modifiers.contains(KeyModifiers::CONTROL);
                    if k.code == KeyCode::Char('q') || ctrl_c {
                        return Ok(!last["complete"].as_bool().unwrap_or(false));
                    }
                }
            }
            match statuses.recv_timeout(Duration::from_millis(50)) {
                Ok(mut v) => {
                    // Only the newest matters.
                    while let Ok(newer) = statuses.try_recv() {
                        v = newer;
                    }
                    let done = v["complete"].as_bool().unwrap_or(false);
                    last = v;
                    if done {
                        terminal.draw(|f| render(f, &last))?;
                        std::thread::sleep(Duration::from_millis(1500));
                        return Ok(false);
                    }
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => return Ok(false),
            }
        }
        Ok(false)
    })();
    ratatui::restore();
    result
}

/// `enclose watch`.
pub fn watch(args: &WatchArgs) -> Result<()> {
    let (session, statuses) = follow(&args.zenoh, &args.swarm)?;
    show(&statuses, &AtomicBool::new(false))?;
    let _ = session.close().wait();
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use ratatui::backend::TestBackend;
    use ratatui::Terminal;

    fn screen(status: &Value) -> String {
        let mut t = Terminal::new(TestBackend::new(110, 32)).unwrap();
        t.draw(|f| render(f, status)).unwrap();
        let buf = t.backend().buffer().clone();
        let mut s = String::new();
        for y in 0..buf.area.height {
            for x in 0..buf.area.width {
                s.push_str(buf[(x, y)].symbol());
            }
            s.push('\n');
        }
        s
    }

    #[test]
    fn the_view_shows_invariants_faults_and_agents() {
        let status = serde_json::json!({
            "swarm": "demo", "tick": 420, "steps": 1000, "t": 4.2, "ticks_per_sec": 812.0,
            "complete": false, "all_hold": false, "s_o": 0.97, "alpha_o": 0.78,
            "gamma_minus": 1e-6, "centroid_distance": 0.2,
            "invariants": [
                {"name": "scale", "status": "unknown", "current": 1e-16, "measured": 2e-16,
                 "tolerance": 1e-9, "min_margin": 1e-9, "first_violation_tick": null},
                {"name": "target-collisions", "status": "violated", "current": 0.07,
                 "measured": 0.05, "tolerance": 0.1, "min_margin": -0.05,
                 "first_violation_tick": 401}
            ],
            "faults": [{"index": 0, "kind": "freeze", "active": true, "reconvergence_secs": null}],
            "agents": [
                {"id": 0, "alive": true, "telemetry": 420, "missed_commands": 0,
                 "rejected_observations": 0, "max_command_age": 0},
                {"id": 1, "alive": false, "telemetry": 200, "missed_commands": 220,
                 "rejected_observations": 3, "max_command_age": 0}
            ]
        });
        let s = screen(&status);
        for needle in [
            "swarm demo",
            "tick 420/1000",
            "812 ticks/s",
            "an invariant was violated",
            "scale",
            "unknown",
            "target-collisions",
            "violated",
            "401",
            "freeze",
            "ACTIVE",
            "GONE",
            "220",
        ] {
            assert!(s.contains(needle), "missing {needle:?} in\n{s}");
        }
    }
}

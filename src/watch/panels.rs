//! The panels of the terminal view: the head, the sparklines, the invariants, the faults and
//! the agents, drawn from a [`View`].

use enclose_core::contracts::report::InvariantStatus;
use enclose_core::contracts::status::Status;
use ratatui::layout::{Constraint, Layout};
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph, Row, Sparkline, Table};
use ratatui::Frame;

use super::view::View;

/// A number for the table: `-` for none (or NaN, a `null` in the status).
fn num(v: impl Into<Option<f64>>) -> String {
    match v.into() {
        Some(0.0) => "0".into(),
        Some(x) if x.is_infinite() => if x > 0.0 { "inf" } else { "-inf" }.into(),
        Some(x) if x.is_nan() => "-".into(),
        Some(x) => format!("{x:.3e}"),
        None => "-".into(),
    }
}

fn verdict_style(status: InvariantStatus) -> Style {
    match status {
        InvariantStatus::Holds => Style::default().fg(Color::Green),
        InvariantStatus::Violated => Style::default().fg(Color::Red).add_modifier(Modifier::BOLD),
        InvariantStatus::Unknown => Style::default().fg(Color::Yellow),
    }
}

/// A series as sparkline heights 1..=8 over its own range (a constant series is a flat
/// line at mid height; NaN is no bar).
fn heights(series: &std::collections::VecDeque<f64>) -> Vec<Option<u64>> {
    let finite = || series.iter().copied().filter(|x| x.is_finite());
    let lo = finite().fold(f64::INFINITY, f64::min);
    let hi = finite().fold(f64::NEG_INFINITY, f64::max);
    series
        .iter()
        .map(|&x| {
            if !x.is_finite() {
                None
            } else if hi - lo <= 1e-12 * hi.abs().max(lo.abs()).max(1e-300) {
                Some(4)
            } else {
                Some(1 + ((x - lo) / (hi - lo) * 7.0).round() as u64)
            }
        })
        .collect()
}

/// Draw `view` into `frame`.
pub fn render(frame: &mut Frame, view: &View) {
    // The head: two lines, then why the run is outside its theory and what the theory
    // claims, measured (a line each).
    let said = view
        .status
        .as_ref()
        .map_or(0, |s| s.outside_theory.len() + s.claims.len());
    let head_lines = 2 + said.min(6) as u16;
    let [top, sparks, inv, lower] = Layout::vertical([
        Constraint::Length(head_lines + 2),
        Constraint::Length(4),
        Constraint::Min(8),
        Constraint::Min(6),
    ])
    .areas(frame.area());
    let [faults_area, agents_area] =
        Layout::horizontal([Constraint::Percentage(40), Constraint::Percentage(60)]).areas(lower);
    let Some(status) = &view.status else {
        let why = view.unreadable.as_deref().map_or(String::new(), |w| {
            format!("the newest message on the status key is not a status: {w}")
        });
        let block = Block::bordered().title(" enclose: waiting for the monitor's status... ");
        frame.render_widget(Paragraph::new(why).block(noted(block, view)), top);
        return;
    };
    render_head(frame, top, status, view);
    render_sparklines(frame, sparks, view);
    render_invariants(frame, inv, status);
    render_faults(frame, faults_area, status);
    render_agents(frame, agents_area, status);
}

/// `block` with the view's note, if any, on its bottom edge.
fn noted<'a>(block: Block<'a>, view: &View) -> Block<'a> {
    match &view.note {
        Some(note) => block.title_bottom(format!(" {note} ")),
        None => block,
    }
}

fn render_head(frame: &mut Frame, area: ratatui::layout::Rect, status: &Status, view: &View) {
    let unreadable = view.unreadable.as_deref();
    let mut head = vec![
        Line::from(vec![
            Span::raw(format!(
                "tick {}/{}  t {} s  {:.0} ticks/s  ",
                status.tick.map_or("-".into(), |t| t.to_string()),
                status.steps,
                status.t.map_or("-".into(), |t| format!("{t:.2}")),
                status.ticks_per_sec
            )),
            Span::styled(
                match (status.complete, status.all_hold) {
                    (true, true) => "COMPLETE, every invariant holds",
                    (true, false) => "COMPLETE, an invariant was violated",
                    (false, true) => "running, no violation so far",
                    (false, false) => "running, an invariant was violated",
                },
                verdict_style(if status.all_hold {
                    InvariantStatus::Holds
                } else {
                    InvariantStatus::Violated
                }),
            ),
        ]),
        match unreadable {
            Some(why) => Line::styled(
                format!("the newest status was not understood: {why}"),
                Style::default().fg(Color::Red),
            ),
            None => Line::from(format!(
                "s_o {}  alpha_o {}  gamma_minus {}  centroid-target {}",
                num(status.s_o),
                num(status.alpha_o),
                num(status.gamma_minus),
                num(status.centroid_distance)
            )),
        },
    ];
    let outside = Style::default()
        .fg(Color::Yellow)
        .add_modifier(Modifier::BOLD);
    for why in &status.outside_theory {
        head.push(Line::styled(format!("OUTSIDE THE THEORY, {why}"), outside));
    }
    for claim in &status.claims {
        let style = if claim.applies {
            Style::default()
        } else {
            Style::default().fg(Color::Yellow)
        };
        head.push(Line::styled(
            format!("measured, not checked: {}", claim.sentence),
            style,
        ));
    }
    frame.render_widget(
        Paragraph::new(head).block(noted(
            Block::bordered().title(format!(" enclose: swarm {} ", status.swarm)),
            view,
        )),
        area,
    );
}

/// A sparkline's end of range, short: `x`, or `10^x` for a series kept as its log10.
fn short(x: f64, log: bool) -> String {
    format!("{:.1e}", if log { 10f64.powf(x) } else { x })
}

fn render_sparklines(frame: &mut Frame, area: ratatui::layout::Rect, view: &View) {
    let areas: [_; 4] = Layout::horizontal([Constraint::Ratio(1, 4); 4]).areas(area);
    // gamma_minus is kept as its log10 and shown as itself.
    let series_names = [
        ("s_o", false),
        ("alpha_o", false),
        ("gamma_minus", true),
        ("smallest margin", false),
    ];
    for ((series, (title, log)), area) in view.history.iter().zip(series_names).zip(areas) {
        let shown_as = |x: f64| num(if log { 10f64.powf(x) } else { x });
        let finite = || series.iter().copied().filter(|x| x.is_finite());
        let newest = series.back().copied().filter(|x| x.is_finite());
        let lo = finite().fold(f64::INFINITY, f64::min);
        let hi = finite().fold(f64::NEG_INFINITY, f64::max);
        let range = if lo.is_finite() {
            format!(
                " {} .. {}{} ",
                short(lo, log),
                short(hi, log),
                if log { " log" } else { "" }
            )
        } else {
            String::new()
        };
        let data = heights(series);
        // The newest points that fit, right-aligned.
        let width = usize::from(area.width.saturating_sub(2));
        let shown = &data[data.len().saturating_sub(width)..];
        frame.render_widget(
            Sparkline::default()
                .data(shown)
                .max(8)
                .style(Style::default().fg(Color::Cyan))
                .block(
                    Block::bordered()
                        .title(format!(" {title} {} ", newest.map_or("-".into(), shown_as)))
                        .title_bottom(range),
                ),
            area,
        );
    }
}

fn render_invariants(frame: &mut Frame, area: ratatui::layout::Rect, status: &Status) {
    let rows: Vec<Row> = status
        .invariants
        .iter()
        .map(|i| {
            Row::new(vec![
                i.name.clone(),
                i.status.name().to_string(),
                num(i.current),
                num(i.measured),
                num(i.tolerance),
                if i.has_margin() {
                    num(i.min_margin)
                } else {
                    "-".into()
                },
                i.first_violation_tick.map_or("-".into(), |t| t.to_string()),
            ])
            .style(verdict_style(i.status))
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
        area,
    );
}

fn render_faults(frame: &mut Frame, area: ratatui::layout::Rect, status: &Status) {
    let faults: Vec<Row> = status
        .faults
        .iter()
        .map(|f| {
            Row::new(vec![
                f.index.to_string(),
                f.kind.clone(),
                if f.active { "ACTIVE" } else { "" }.to_string(),
                f.reconvergence_secs
                    .map_or("-".into(), |t| format!("{t:.2} s")),
            ])
            .style(if f.active {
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
        area,
    );
}

fn render_agents(frame: &mut Frame, area: ratatui::layout::Rect, status: &Status) {
    let agents: Vec<Row> = status
        .agents
        .iter()
        .map(|a| {
            Row::new(vec![
                a.id.to_string(),
                match a.alive {
                    Some(true) => "alive",
                    Some(false) => "GONE",
                    None => "?",
                }
                .to_string(),
                a.missed_commands.to_string(),
                a.rejected_observations.to_string(),
                a.max_command_age.to_string(),
                a.telemetry.to_string(),
            ])
            .style(if a.alive == Some(false) {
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
        area,
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use enclose_core::contracts::report::Reading;
    use enclose_core::contracts::status::InvariantNow;
    use ratatui::backend::TestBackend;
    use ratatui::Terminal;

    fn screen(view: &View) -> String {
        let mut t = Terminal::new(TestBackend::new(110, 32)).unwrap();
        t.draw(|f| render(f, view)).unwrap();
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

    /// A status as the monitor publishes it, at `tick` with `s_o` and `gamma_minus`.
    fn status(tick: u64, s_o: f64, gamma_minus: f64) -> Status {
        let json = serde_json::json!({
            "swarm": "demo", "tick": tick, "steps": 1000, "t": 4.2, "ticks_per_sec": 812.0,
            "ticks_seen": tick + 1, "gamma": 1.0,
            "complete": false, "all_hold": false, "s_o": s_o, "alpha_o": 0.78,
            "gamma_minus": gamma_minus, "centroid_distance": 0.2,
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
        serde_json::from_value(json).unwrap()
    }

    #[test]
    fn the_view_shows_invariants_faults_and_agents() {
        let mut view = View::default();
        view.push(Ok(status(420, 0.97, 1e-6)));
        let s = screen(&view);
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

    /// The sparklines follow the statuses: a decaying gamma_minus climbs down from the
    /// left, a constant s_o is one flat line at mid height, and the newest value and the
    /// range are in the frame.
    #[test]
    fn sparklines_show_the_course_of_the_run() {
        let mut view = View::default();
        for k in 0..50u32 {
            view.push(Ok(status(u64::from(k), 0.97, 10f64.powi(-(k as i32)))));
        }
        let g = heights(&view.history[2]);
        assert_eq!((g[0], g[49]), (Some(8), Some(1)));
        assert!(heights(&view.history[0]).iter().all(|h| *h == Some(4)));
        let s = screen(&view);
        for needle in [
            "s_o 9.700e-1",
            "gamma_minus 1.000e-49",
            "1.0e-49 .. 1.0e0 log",
            "smallest margin",
        ] {
            assert!(s.contains(needle), "missing {needle:?} in\n{s}");
        }
    }

    /// A run outside its law's theory says so, and what the theory claims, measured.
    #[test]
    fn the_view_says_a_run_is_outside_the_theory() {
        let mut s = status(420, 0.97, 1e-6);
        s.outside_theory = vec!["equal-gains: unequal measurement scales".into()];
        s.claims = vec![serde_json::from_value(serde_json::json!({
            "name": "lemma-5.1", "claim": "s_o constant (Lemma 5.1)", "applies": false,
            "why_not": "unequal effective gains", "measured": 0.077, "tolerance": 1e-9,
            "borne_out": false, "ticks": 419,
            "sentence": "s_o moved 7.7 % over the run (Lemma 5.1 does not apply: unequal effective gains)"
        }))
        .unwrap()];
        let mut view = View::default();
        view.push(Ok(s));
        let screen = screen(&view);
        for needle in [
            "OUTSIDE THE THEORY, equal-gains: unequal measurement scales",
            "measured, not checked: s_o moved 7.7 % over the run (Lemma 5.1 does not apply",
            "tick 420/1000",
            "target-collisions",
        ] {
            assert!(screen.contains(needle), "missing {needle:?} in\n{screen}");
        }
    }

    /// The smallest margin leaves out the counts (`commands`, `ticks`), whose margin is 0 on
    /// every passing run: told by their reading, or, from an older monitor, their zero
    /// tolerance.
    #[test]
    fn the_smallest_margin_leaves_out_the_counts() {
        let mut s = status(420, 0.97, 1e-6);
        s.invariants.remove(1);
        let count = |name: &str, reading| InvariantNow {
            name: name.into(),
            status: InvariantStatus::Holds,
            current: 0.0,
            measured: 0.0,
            tolerance: 0.0,
            min_margin: 0.0,
            first_violation_tick: None,
            reading,
        };
        s.invariants.push(count("commands", Some(Reading::Count)));
        s.invariants.push(count("ticks", None));
        let mut view = View::default();
        view.push(Ok(s));
        assert_eq!(view.history[3].back().copied(), Some(1e-9));
        let screen = screen(&view);
        let row = screen.lines().find(|l| l.contains("commands")).unwrap();
        assert!(row.contains(" - "), "no margin for a count: {row}");
    }

    /// A message on the status key that is not a status is said so, not drawn as zeros.
    #[test]
    fn a_message_that_is_not_a_status_is_named() {
        let mut view = View::default();
        view.push(serde_json::from_str::<Status>("{\"tick\": 3}").map_err(|e| e.to_string()));
        let s = screen(&view);
        assert!(s.contains("waiting for the monitor's status"), "{s}");
        assert!(s.contains("not a status: missing field"), "{s}");
        view.push(Ok(status(420, 0.97, 1e-6)));
        view.push(Err("expected value".into()));
        let s = screen(&view);
        assert!(s.contains("tick 420/1000"), "{s}");
        assert!(
            s.contains("the newest status was not understood: expected value"),
            "{s}"
        );
    }

    /// The launcher's note (where Foxglove connects) is in sight before the first status
    /// and after it.
    #[test]
    fn the_note_is_shown_at_the_top() {
        let mut view = View::default();
        view.set_note(Some("foxglove: serving ws://127.0.0.1:8765".into()));
        assert!(screen(&view).contains("foxglove: serving ws://127.0.0.1:8765"));
        view.push(Ok(status(420, 0.97, 1e-6)));
        let s = screen(&view);
        assert!(
            s.contains("tick 420/1000") && s.contains("ws://127.0.0.1:8765"),
            "{s}"
        );
    }
}

//! The terminal view of a run (`enclose watch`, `enclose run --tui`): it follows the
//! monitor's JSON status on `enclose/<swarm>/monitor/status` like any other Zenoh client
//! would, and draws per invariant its current error, margin and verdict, the swarm's tick
//! rate, the declared faults and per-agent health. Press `q` (or Ctrl-C) to leave.
//!
//! `view` holds what the screen shows (the newest status, the sparklines' history),
//! `panels` draws it; this file follows the status key and runs the terminal.

mod panels;
mod view;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::sync::Mutex;
use std::time::Duration;

use anyhow::{Context, Result};
use enclose_core::contracts::status::Status;
use enclose_core::keys::Keys;
use enclose_node::session::{DefaultRole, ZenohArgs};
use ratatui::crossterm::event::{self, Event as TermEvent, KeyCode, KeyModifiers};
use zenoh::Wait;

use panels::render;
use view::View;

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

pub type Heard = Result<Status, String>;

/// Statuses of swarm `swarm`, newest last, from a session of our own.
pub fn follow(zenoh: &ZenohArgs, swarm: &str) -> Result<(zenoh::Session, Receiver<Heard>)> {
    let keys = Keys::new(swarm)?;
    let session = zenoh
        .open(DefaultRole::Connector, Duration::from_secs(30))
        .context("opening a Zenoh session to watch the run")?;
    let (tx, rx) = mpsc::channel();
    // A background subscriber: it lives as long as the session.
    session
        .declare_subscriber(keys.monitor_status())
        .callback(move |s| {
            let heard = serde_json::from_slice::<Status>(&s.payload().to_bytes())
                .map_err(|e| e.to_string());
            let _ = tx.send(heard);
        })
        .background()
        .wait()
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok((session, rx))
}

/// Draw statuses from `statuses` until the run is complete, `stop` is set, or the user
/// presses `q` or Ctrl-C, with `note`'s newest line at the top. Returns whether the user
/// asked to leave early.
pub fn show(
    statuses: &Receiver<Heard>,
    stop: &AtomicBool,
    note: &Mutex<Option<String>>,
) -> Result<bool> {
    let mut terminal = ratatui::init();
    let result = (|| -> Result<bool> {
        let mut view = View::default();
        while !stop.load(Ordering::Relaxed) {
            view.set_note(note.lock().unwrap_or_else(|p| p.into_inner()).clone());
            terminal.draw(|f| render(f, &view))?;
            if event::poll(Duration::from_millis(50))? {
                if let TermEvent::Key(k) = event::read()? {
                    let ctrl_c =
                        k.code == KeyCode::Char('c') && k.modifiers.contains(KeyModifiers::CONTROL);
                    if k.code == KeyCode::Char('q') || ctrl_c {
                        return Ok(!view.complete());
                    }
                }
            }
            match statuses.recv_timeout(Duration::from_millis(50)) {
                Ok(heard) => {
                    view.push(heard);
                    // Every one goes into the sparklines; the newest is drawn.
                    while let Ok(newer) = statuses.try_recv() {
                        view.push(newer);
                    }
                    if view.complete() {
                        terminal.draw(|f| render(f, &view))?;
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
    show(&statuses, &AtomicBool::new(false), &Mutex::new(None))?;
    let _ = session.close().wait();
    Ok(())
}

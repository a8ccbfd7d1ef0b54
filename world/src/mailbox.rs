//! The world's inbox: what Zenoh's callbacks hand to the world's main thread, and when they
//! wake it. A lockstep tick waits for n commands; waking the main thread for each would cost
//! n thread hand-offs per tick. So the waiter says how many commands it still needs, and a
//! callback wakes it only when that many are queued, or on anything else (a token coming or
//! going). In realtime nobody waits (the loop sleeps to the next tick and drains), so the
//! callbacks wake nobody.

use std::collections::VecDeque;
use std::sync::{Condvar, Mutex, MutexGuard};
use std::time::Instant;

use crate::link::Event;

/// Events in arrival order, with the count of commands among them.
#[derive(Debug, Default)]
struct Queue {
    events: VecDeque<Event>,
    commands: usize,
    /// A waiter is parked until this many commands are queued (or anything else comes).
    wake_at: Option<usize>,
}

impl Queue {
    /// Whether a waiter that needs `want` commands has enough to go on.
    fn ready(&self, want: usize) -> bool {
        self.events.len() > self.commands || (self.commands > 0 && self.commands >= want)
    }

    fn pop(&mut self) -> Option<Event> {
        let e = self.events.pop_front()?;
        if matches!(e, Event::Command { .. }) {
            self.commands -= 1;
        }
        Some(e)
    }
}

/// The inbox, shared by Zenoh's callbacks (which push) and the world's main thread.
#[derive(Debug, Default)]
pub struct Mailbox {
    queue: Mutex<Queue>,
    ready: Condvar,
}

impl Mailbox {
    fn lock(&self) -> MutexGuard<'_, Queue> {
        self.queue.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Queue `event`; wake the waiter if it now has what it waits for.
    pub fn push(&self, event: Event) {
        let mut q = self.lock();
        if matches!(event, Event::Command { .. }) {
            q.commands += 1;
        }
        q.events.push_back(event);
        if q.wake_at.is_some_and(|want| q.ready(want)) {
            q.wake_at = None;
            drop(q);
            self.ready.notify_one();
        }
    }

    /// The oldest event, once `want` commands (at least one) or any other event are queued;
    /// whatever is queued once `deadline` has passed (`None` if nothing).
    pub fn next(&self, deadline: Instant, want: usize) -> Option<Event> {
        let want = want.max(1);
        let mut q = self.lock();
        loop {
            if q.ready(want) {
                return q.pop();
            }
            let now = Instant::now();
            if now >= deadline {
                return q.pop();
            }
            q.wake_at = Some(want);
            q = self
                .ready
                .wait_timeout(q, deadline - now)
                .unwrap_or_else(|p| p.into_inner())
                .0;
            q.wake_at = None;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use enclose_core::keys::Role;
    use enclose_core::wire::{Command, Header, NodeId};
    use std::sync::Arc;
    use std::time::Duration;

    fn command(k: usize) -> Event {
        Event::Command {
            agent_id: k,
            command: Command {
                header: Header::new(NodeId::Agent(k as u32), 0, 0),
                velocity: [0.0, 0.0],
                report: None,
            },
            received: Instant::now(),
        }
    }

    fn token() -> Event {
        Event::Liveliness {
            role: Role::Agent,
            id: 0,
            present: false,
        }
    }

    #[test]
    fn a_waiter_for_three_commands_gets_them_in_order_after_the_third() {
        let mb = Arc::new(Mailbox::default());
        let pusher = mb.clone();
        let far = Instant::now() + Duration::from_secs(30);
        let t = std::thread::spawn(move || {
            for k in 0..3 {
                pusher.push(command(k));
            }
        });
        let mut got = Vec::new();
        for _ in 0..3 {
            match mb.next(far, 3 - got.len()) {
                Some(Event::Command { agent_id, .. }) => got.push(agent_id),
                other => panic!("expected a command, got {other:?}"),
            }
        }
        t.join().unwrap();
        assert_eq!(got, vec![0, 1, 2]);
        assert!(mb.lock().events.is_empty() && mb.lock().commands == 0);
    }

    #[test]
    fn anything_but_a_command_is_handed_over_at_once() {
        let mb = Mailbox::default();
        mb.push(command(0));
        mb.push(token());
        let far = Instant::now() + Duration::from_secs(30);
        // One command of the five wanted, but a token is queued: both come out, in order.
        assert!(matches!(
            mb.next(far, 5),
            Some(Event::Command { agent_id: 0, .. })
        ));
        assert!(matches!(mb.next(far, 5), Some(Event::Liveliness { .. })));
    }

    #[test]
    fn at_the_deadline_whatever_is_queued_comes_out() {
        let mb = Mailbox::default();
        let past = Instant::now();
        assert!(mb.next(past, 2).is_none());
        mb.push(command(1));
        let soon = Instant::now() + Duration::from_millis(20);
        // Two wanted, one queued: it comes out once the deadline passes.
        assert!(matches!(
            mb.next(soon, 2),
            Some(Event::Command { agent_id: 1, .. })
        ));
        assert!(Instant::now() >= soon);
        assert!(mb.next(Instant::now(), 1).is_none());
    }
}

//! The robot link's own thread: the link's calls (which may block for seconds on a frozen
//! board) run there, one after the other, a stop ahead of the jobs waiting before it, and
//! their answers go back to the robot thread as [`ToHub::Link`] with the time they came.

use super::ToHub;
use super::clock::Clock;
use super::shell::Parting;
use crate::link::HeadLink;
use headcal_hub::{LinkCommand, LinkEvent};
use std::collections::VecDeque;
use std::sync::mpsc::{self, Receiver, Sender, SyncSender};
use std::time::{Duration, Instant};

/// How often the shutdown's halt polls the head while it comes to rest.
const HALT_POLL: Duration = Duration::from_millis(5);

/// What the robot thread asks of the link's thread.
pub(super) enum Job {
    /// A hub command, answered with [`ToHub::Link`].
    Command(LinkCommand),
    /// Stop, answering nobody (the guard of a bug).
    StopUnasked,
    /// The bridge stops: stop the head, poll until it is at rest (for `rest` at most),
    /// say so on `done`, and end.
    Halt {
        rest: Duration,
        /// Why the hub holds the link lost, if it does (for the answer's words).
        lost: Option<String>,
        done: SyncSender<Parting>,
    },
}

/// The robot thread's end of the link's thread: the link's calls (which may block for
/// seconds on a frozen board) run there, and their answers come back as [`ToHub::Link`]
/// with the time they came, so that nothing else waits for the board.
pub(super) struct LinkHandle {
    jobs: Sender<Job>,
    /// A poll is on its way, since then: the next ones are skipped until it is answered
    /// (a blocked link does not pile them up).
    pub polling: Option<Instant>,
    /// The hub was told the link is lost because a poll went unanswered.
    pub told_stuck: bool,
}

impl LinkHandle {
    pub fn start(
        link: Box<dyn HeadLink>,
        clock: Clock,
        answers: Sender<ToHub>,
    ) -> std::io::Result<LinkHandle> {
        let (jobs, rx) = mpsc::channel();
        std::thread::Builder::new()
            .name("robot-link".into())
            .spawn(move || link_thread(link, clock, rx, answers))?;
        Ok(LinkHandle {
            jobs,
            polling: None,
            told_stuck: false,
        })
    }

    pub fn send(&self, job: Job) {
        // A link thread that is gone (it panicked) leaves the commands unanswered: the
        // hub's deadlines (a stop's answer, the IMU's stall) say so.
        let _ = self.jobs.send(job);
    }
}

/// The link's thread: carries out each job in order, answering the hub's commands with
/// their events at the time the link returned; a stop goes first ([`next_job`]).
fn link_thread(
    mut link: Box<dyn HeadLink>,
    clock: Clock,
    jobs: Receiver<Job>,
    answers: Sender<ToHub>,
) {
    let mut queue = VecDeque::new();
    loop {
        if queue.is_empty() {
            match jobs.recv() {
                Ok(job) => queue.push_back(job),
                Err(_) => return,
            }
        }
        queue.extend(jobs.try_iter());
        let (job, cancelled) = next_job(&mut queue);
        if cancelled > 0 {
            let events = (0..cancelled)
                .map(|_| LinkEvent::MoveRefused {
                    reason: "not sent: a stop came before the move reached the robot".into(),
                })
                .collect();
            let answer = ToHub::Link {
                at: clock.now(),
                poll: false,
                events,
            };
            if answers.send(answer).is_err() {
                return;
            }
        }
        match job {
            Job::Command(command) => {
                let poll = command == LinkCommand::Poll;
                let events = carry_out(&mut *link, &clock, command);
                let answer = ToHub::Link {
                    at: clock.now(),
                    poll,
                    events,
                };
                if answers.send(answer).is_err() {
                    return;
                }
            }
            Job::StopUnasked => {
                let _ = link.stop();
            }
            Job::Halt { rest, lost, done } => {
                let parting = match link.stop() {
                    Ok(()) => {
                        // Let the head come to rest before the clients are told and the
                        // process ends.
                        let deadline = Instant::now() + rest;
                        while link.is_moving() && Instant::now() < deadline {
                            std::thread::sleep(HALT_POLL);
                            if link.poll(clock.now()).is_err() {
                                break;
                            }
                        }
                        if link.is_moving() {
                            Parting::Unconfirmed(format!(
                                "the head still moved {} s after the stop",
                                rest.as_secs_f64()
                            ))
                        } else {
                            Parting::AtRest
                        }
                    }
                    Err(e) => Parting::Unconfirmed(match lost {
                        Some(lost) => {
                            format!("the robot link was lost ({lost}), and the stop: {e}")
                        }
                        None => format!("the stop failed: {e}"),
                    }),
                };
                let _ = done.send(parting);
                return;
            }
        }
    }
}

/// Whether `job` stops the head.
fn is_stop(job: &Job) -> bool {
    matches!(
        job,
        Job::Command(LinkCommand::Stop) | Job::StopUnasked | Job::Halt { .. }
    )
}

/// The job to carry out next, taken from `queue` (not empty): the first stop when one is
/// waiting, ahead of everything queued before it (a poll waits; a move queued before a stop
/// is never sent, and counted as cancelled: the hub is told it was refused); else the
/// oldest job. (A call in progress cannot be overtaken: the link is one connection.)
fn next_job(queue: &mut VecDeque<Job>) -> (Job, usize) {
    let Some(at) = queue.iter().position(is_stop) else {
        return (queue.pop_front().expect("a job"), 0);
    };
    let mut cancelled = 0;
    let mut kept = VecDeque::new();
    for job in queue.drain(..at) {
        match job {
            Job::Command(LinkCommand::Move { .. }) => cancelled += 1,
            other => kept.push_back(other),
        }
    }
    let stop = queue.pop_front().expect("the stop");
    kept.append(queue);
    *queue = kept;
    (stop, cancelled)
}

/// One command on the link, and what it answers.
fn carry_out(link: &mut dyn HeadLink, clock: &Clock, command: LinkCommand) -> Vec<LinkEvent> {
    let now = clock.now();
    match command {
        LinkCommand::Poll => match link.poll(now) {
            Ok(()) => {
                let mut events = vec![LinkEvent::State {
                    encoders: link.encoders(),
                    moving: link.is_moving(),
                }];
                events.extend(
                    link.take_imu()
                        .into_iter()
                        .map(|(time, observation)| LinkEvent::Imu { time, observation }),
                );
                events.push(LinkEvent::Polled);
                events
            }
            Err(e) => vec![LinkEvent::Lost {
                reason: e.to_string(),
            }],
        },
        LinkCommand::Move { target, speed } => vec![match link.start_move(target, speed) {
            Ok(()) => LinkEvent::MoveStarted,
            Err(e) => LinkEvent::MoveRefused {
                reason: e.to_string(),
            },
        }],
        LinkCommand::Stop => vec![match link.stop() {
            Ok(()) => LinkEvent::Stopped,
            Err(e) => LinkEvent::StopFailed {
                reason: e.to_string(),
            },
        }],
        // Injected on the robot thread (the fault handle is no link I/O).
        LinkCommand::Inject { .. } => Vec::new(),
    }
}

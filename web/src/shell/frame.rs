//! One frame: the page's events, the robot link, the core, the 3D view and the page.

use super::{Inner, perf_now};
use crate::app::{Level, Mode};
use crate::dom::view::{self, ViewInfo};
use crate::quality::{RenderScale, ScaleChange};
use crate::scene::HeadScene;

impl Inner {
    /// Page time in seconds from a frame's or a tick's milliseconds, never going back.
    fn clock(&mut self, now_ms: f64) -> f64 {
        self.clock = self.clock.max(now_ms / 1000.0);
        self.clock
    }

    /// A keep-alive tick: the robot link and the calibration, without the page.
    pub(super) fn keep_alive(&mut self, now_ms: f64) {
        let now = self.clock(now_ms);
        self.route(now);
        self.app.tick(now);
        self.route(now);
    }

    /// The technician's input handled now (a STOP was pressed): every queued event in the
    /// order they came, the STOP among them, sent at once. The robot's news waits until the
    /// STOP is out (a pose's samples can cost the core a fit: issue 20, point 3).
    pub(super) fn pressed(&mut self, now_ms: f64) {
        let now = self.clock(now_ms);
        for e in self.dom.drain_events() {
            self.ui(now, e);
        }
    }

    /// How often the keep-alive should tick now (ms).
    pub(super) fn tick_ms(&self) -> f64 {
        self.live
            .as_ref()
            .map_or(super::TICK_MS_IDLE, |l| l.tick_ms())
    }

    pub(super) fn frame(&mut self, now_ms: f64) {
        let t0 = perf_now();
        let now = self.clock(now_ms);
        // The robot's news first, so a click is judged on the latest IMU and encoders.
        self.route(now);
        for e in self.dom.drain_events() {
            self.ui(now, e);
        }
        for (level, text) in self.notices.take() {
            self.app.say(now, level, text);
        }
        self.route(now);
        self.app.tick(now);
        self.route(now);
        if self.basin_running {
            if let Some(job) = self.basin.as_mut() {
                let start = perf_now();
                job.run_while(|| perf_now() - start < 6.0);
                self.basin_running = !job.is_done();
            }
        }
        self.update_view(now);
        self.take_calib_file(now);
        let zero = run_zero(&self.app);
        let calib = self.calib.view(self.app.report.as_ref(), zero);
        let info = ViewInfo {
            backend: &self.backend,
            basin: self.basin.as_ref(),
            basin_running: self.basin_running,
            shown_angles: self.shown_angles,
            watching: self.live.as_ref().is_some_and(|l| l.watching()),
            log_details: self.log_details,
            calib,
        };
        view::render(&self.dom, &self.app, now, &info);
        let work = perf_now() - t0;
        let calibrating = self.app.is_calibrating();
        if let (Some(last), true) = (self.stats.last_frame(), self.renderer.is_some()) {
            // The basin explorer's slices are the page's work, not the view's: not judged.
            if !self.basin_running {
                let pct = |s: &RenderScale| s.scale() * 100.0;
                let said = match self.scale.frame(now_ms - last, work) {
                    ScaleChange::None => None,
                    ScaleChange::Shrunk => Some(format!(
                        "3D view drawn at {:.0}% resolution to keep it smooth (?scale=1: full)",
                        pct(&self.scale)
                    )),
                    ScaleChange::Restored => Some(format!(
                        "3D view back at {:.0}%: fewer pixels did not make frames faster",
                        pct(&self.scale)
                    )),
                };
                if let Some(text) = said {
                    self.app.say(now, Level::Debug, text);
                }
            }
        }
        self.stats.record(now_ms, work, calibrating);
    }

    /// Carries the app's requests to the robot, and nothing back (a STOP's first half).
    pub(super) fn send_requests(&mut self, now: f64) {
        match (self.app.mode, self.offline.as_mut(), self.live.as_mut()) {
            (Mode::Offline, Some(robot), _) => {
                while let Some(r) = self.app.poll_request() {
                    robot.handle(now, r);
                }
            }
            (Mode::Live, _, Some(link)) => {
                while let Some(r) = self.app.poll_request() {
                    link.send(now, &r, &mut self.app);
                }
            }
            // The next route says what no robot carried.
            _ => {}
        }
    }

    /// Carries requests to the robot and its reports back.
    pub(super) fn route(&mut self, now: f64) {
        match (self.app.mode, self.offline.as_mut(), self.live.as_mut()) {
            (Mode::Offline, Some(robot), _) => {
                while let Some(r) = self.app.poll_request() {
                    robot.handle(now, r);
                }
                // The offline robot answers at once: no answer to match.
                while self.app.take_pressed_stop() {}
                for i in robot.tick(now) {
                    self.app.handle(now, i);
                }
            }
            (Mode::Live, _, Some(link)) => {
                link.poll(now, &mut self.app);
                while let Some(r) = self.app.poll_request() {
                    link.send(now, &r, &mut self.app);
                }
            }
            _ => {
                while let Some(r) = self.app.poll_request() {
                    if r == crate::robot::RobotRequest::Stop && self.app.take_pressed_stop() {
                        continue; // said loudly when pressed
                    }
                    self.app
                        .not_sent(now, &r, "no robot is connected to this page");
                }
            }
        }
    }

    fn update_view(&mut self, now: f64) {
        let dt = self.last_now.map_or(0.0, |t| (now - t).clamp(0.0, 0.25));
        self.last_now = Some(now);
        // The encoder stream comes at 20-30 Hz: ease towards it so the head glides.
        let target = match &self.offline {
            Some(r) if self.app.mode == Mode::Offline => r.encoders(now),
            _ => self.app.encoders,
        };
        let k = if self.app.mode == Mode::Offline {
            1.0
        } else {
            1.0 - (-dt * 14.0).exp()
        };
        self.shown_encoders = self.shown_encoders + (target - self.shown_encoders) * k;
        self.shown_angles = self.shown_encoders + self.app.view_offset();
        if let Some(obs) = &self.app.imu.last {
            let u = obs.imu.up();
            let a = 1.0 - (-dt * 6.0).exp();
            let prev = self.up.unwrap_or([u.x, u.y, u.z]);
            self.up = Some([
                prev[0] + (u.x - prev[0]) * a,
                prev[1] + (u.y - prev[1]) * a,
                prev[2] + (u.z - prev[2]) * a,
            ]);
        }
        let Some(r) = self.renderer.as_mut() else {
            return;
        };
        let (w, h) = scaled(self.dom.canvas_pixels(), self.scale.scale());
        if self.dom.canvas.width() != w || self.dom.canvas.height() != h {
            self.dom.canvas.set_width(w);
            self.dom.canvas.set_height(h);
        }
        r.resize(w, h);
        let scene = HeadScene {
            head: self.app.config.head,
            angles: self.shown_angles,
            up_in_sensor: self.up,
            ghost: true,
        };
        match r.render(&scene, &self.camera) {
            Ok(()) => {
                if self.stats.first_frame_ms.is_none() {
                    crate::render::mark("headcal:first-frame");
                    self.stats.first_frame_ms = Some(perf_now());
                }
            }
            Err(e) => {
                self.app.say(now, Level::Error, format!("3D view: {e}"));
                self.renderer = None;
                self.backend = "failed".into();
            }
        }
    }
}

/// The robot's zero during the run, which the iCub export adds to the offsets (they are
/// relative to it): the result's origin's, zero without a result.
pub(super) fn run_zero(app: &crate::app::App) -> headcal_core::Joints {
    app.origin
        .as_ref()
        .map_or(headcal_core::Joints::ZERO, |o| o.zero)
}

/// The drawing buffer's size at `scale` of the canvas's device pixels.
fn scaled((w, h): (u32, u32), scale: f64) -> (u32, u32) {
    let f = |v: u32| ((v as f64 * scale).round() as u32).max(1);
    (f(w), f(h))
}

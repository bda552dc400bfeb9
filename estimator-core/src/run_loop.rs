//! The run loop: a filter over time-ordered events, whichever the model.
//!
//! A [`Source`] is the events in time order (the rows of a log, the epochs of an observation
//! file) with their times; a [`Step`] is what one model does with them. [`run`] goes through
//! the events once: at each event after the first it predicts the filter over the time since
//! the previous event when that time is positive (and notes the event as a repeated time
//! otherwise), then fuses the event's measurements, and records the row the step returns.
//! What it saw of the time stamps ([`Times`]: repeated times with the first) and the long
//! steps of a source ([`long_steps`]) are there for an end-of-run report of suspicious input.
//!
//! The loop owns the order (predict, then fuse; no prediction over a step that is not
//! positive); the step owns the model (what to predict with, what to fuse, what to record,
//! how its errors read). The ready-made models' runs (`estimator_models::ahrs::broad::filter`,
//! `estimator_models::gnss::positioning::run_ekf`, `estimator_models::gnss_ins::run`) and the
//! command-line program's run every model this way. A source whose filter keeps its own clock
//! gives the intervals itself ([`Source::interval`]): the IMU and GNSS run merges its two
//! streams into one and predicts up to each event more than 1 ns after the clock, giving 0
//! (no prediction) for the others.
//!
//! # Example
//!
//! A constant-velocity Kalman filter, position only measured, over fixes at irregular times
//! (one of them repeated):
//!
//! ```
//! use approx::assert_relative_eq;
//! use estimator_core::nalgebra::{Matrix2, Vector2};
//! use estimator_core::run_loop::{self, Source, Step};
//!
//! /// Position fixes (t, p).
//! struct Fixes(Vec<(f64, f64)>);
//!
//! impl Source for Fixes {
//!     fn len(&self) -> usize {
//!         self.0.len()
//!     }
//!     fn time(&self, k: usize) -> f64 {
//!         self.0[k].0
//!     }
//! }
//!
//! /// x = (p, v), P; position σ 0.1 m, a nearly constant velocity.
//! struct Cv<'a> {
//!     fixes: &'a Fixes,
//!     x: Vector2<f64>,
//!     P: Matrix2<f64>,
//! }
//!
//! impl Step for Cv<'_> {
//!     type Out = f64;
//!     type Error = String;
//!
//!     #[allow(non_snake_case)]
//!     fn predict(&mut self, _k: usize, dt: f64) -> Result<(), String> {
//!         let F = Matrix2::new(1.0, dt, 0.0, 1.0);
//!         self.x = F * self.x;
//!         self.P = F * self.P * F.transpose() + Matrix2::new(0.0, 0.0, 0.0, 1e-6 * dt);
//!         Ok(())
//!     }
//!
//!     #[allow(non_snake_case)]
//!     fn fuse(&mut self, k: usize) -> Result<f64, String> {
//!         let z = self.fixes.0[k].1;
//!         let S = self.P[(0, 0)] + 0.01;
//!         let K = self.P.column(0) / S;
//!         self.x += K * (z - self.x[0]);
//!         let KH = K * self.P.row(0);
//!         self.P -= KH;
//!         Ok(self.x[1])
//!     }
//! }
//!
//! // A target at 2 m/s.
//! let fixes = Fixes([0.0, 0.5, 1.0, 1.0, 2.0, 2.5, 4.0].map(|t| (t, 2.0 * t)).to_vec());
//! let mut cv = Cv { fixes: &fixes, x: Vector2::zeros(), P: Matrix2::new(100.0, 0.0, 0.0, 100.0) };
//! let run = run_loop::run(&fixes, &mut cv, &mut |_| {}).unwrap();
//! assert_eq!(run.out.len(), 7);
//! assert_relative_eq!(run.out[6], 2.0, epsilon = 1e-2);
//! assert_eq!(run.times.repeats, 1);
//! assert_eq!(run.times.first_repeat, Some((1.0, 3)));
//! // Steps of 0.5, 0.5, 1, 0.5 and 1.5 s: the median is 0.5 s, none is 5 times longer.
//! assert_eq!(run_loop::long_steps(&fixes, 5.0), None);
//! assert_eq!(run_loop::long_steps(&fixes, 2.5), Some((1, (1.5, 2.5))));
//! ```

/// Events in time order, by index.
pub trait Source {
    /// The number of events.
    fn len(&self) -> usize;

    /// Whether there is no event.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The time of event `k` (s), for the report.
    fn time(&self, k: usize) -> f64;

    /// The time from event `k − 1` to event `k` (s), `k ≥ 1`: by default the difference of
    /// their times; a source whose time stamps are not plain seconds gives its own.
    fn interval(&self, k: usize) -> f64 {
        self.time(k) - self.time(k - 1)
    }
}

impl<S: Source + ?Sized> Source for &S {
    fn len(&self) -> usize {
        (**self).len()
    }

    fn time(&self, k: usize) -> f64 {
        (**self).time(k)
    }

    fn interval(&self, k: usize) -> f64 {
        (**self).interval(k)
    }
}

/// The steps of `source` longer than `factor` times the median step (the upper median of the
/// positive steps): how many, and the longest with the time it starts at (the last of equal
/// ones); `None` without any.
pub fn long_steps(source: &(impl Source + ?Sized), factor: f64) -> Option<(usize, (f64, f64))> {
    let steps = || {
        (1..source.len())
            .map(|k| (source.interval(k), source.time(k - 1)))
            .filter(|s| s.0 > 0.0)
    };
    let mut sorted: Vec<f64> = steps().map(|s| s.0).collect();
    sorted.sort_by(f64::total_cmp);
    let median = sorted.get(sorted.len() / 2).copied().unwrap_or(0.0);
    let long = || steps().filter(|s| median > 0.0 && s.0 > factor * median);
    let longest = long().max_by(|a, b| a.0.total_cmp(&b.0))?;
    Some((long().count(), longest))
}

/// What one model does at each event.
pub trait Step {
    /// The row recorded after each event.
    type Out;
    /// What stops the run.
    type Error;

    /// Predicts from event `k − 1` to event `k`, `dt > 0` apart.
    fn predict(&mut self, k: usize, dt: f64) -> Result<(), Self::Error>;

    /// Fuses event `k`'s measurements (at the first event, whatever starts the filter) and
    /// returns the row to record.
    fn fuse(&mut self, k: usize) -> Result<Self::Out, Self::Error>;
}

impl<S: Step + ?Sized> Step for &mut S {
    type Out = S::Out;
    type Error = S::Error;

    fn predict(&mut self, k: usize, dt: f64) -> Result<(), S::Error> {
        (**self).predict(k, dt)
    }

    fn fuse(&mut self, k: usize) -> Result<S::Out, S::Error> {
        (**self).fuse(k)
    }
}

/// What [`run`] saw of the time stamps.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Times {
    /// Events whose time is not after the previous event's (no prediction before them).
    pub repeats: usize,
    /// The first of them: its time (s) and index.
    pub first_repeat: Option<(f64, usize)>,
}

/// A finished run: the row of every event, and the time stamps' report.
#[derive(Debug, Clone, PartialEq)]
pub struct Run<O> {
    /// One row per event, in order.
    pub out: Vec<O>,
    /// What the time stamps looked like.
    pub times: Times,
}

/// Runs `step` over the events of `source` (see the [module](self)); `progress` is called with
/// each event's index first. The first error of a step ends the run.
pub fn run<S: Step>(
    source: &(impl Source + ?Sized),
    step: &mut S,
    progress: &mut dyn FnMut(usize),
) -> Result<Run<S::Out>, S::Error> {
    let n = source.len();
    let mut out = Vec::with_capacity(n);
    let mut times = Times::default();
    for k in 0..n {
        progress(k);
        if k > 0 {
            let dt = source.interval(k);
            if dt > 0.0 {
                step.predict(k, dt)?;
            } else {
                times.repeats += 1;
                times.first_repeat.get_or_insert((source.time(k), k));
            }
        }
        out.push(step.fuse(k)?);
    }
    Ok(Run { out, times })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Times as a source.
    struct At(Vec<f64>);

    impl Source for At {
        fn len(&self) -> usize {
            self.0.len()
        }
        fn time(&self, k: usize) -> f64 {
            self.0[k]
        }
    }

    /// A "filter" that integrates time: its row is the time predicted so far and the event.
    #[derive(Default)]
    struct Clock {
        t: f64,
        predicted: Vec<usize>,
    }

    impl Step for Clock {
        type Out = (f64, usize);
        type Error = String;
        fn predict(&mut self, k: usize, dt: f64) -> Result<(), String> {
            self.t += dt;
            self.predicted.push(k);
            Ok(())
        }
        fn fuse(&mut self, k: usize) -> Result<(f64, usize), String> {
            if k == 4 {
                return Err("stop".into());
            }
            Ok((self.t, k))
        }
    }

    #[test]
    fn predicts_over_positive_steps_and_reports_repeats_and_long_steps() {
        let source = At(vec![1.0, 1.5, 1.5, 2.0]);
        let mut clock = Clock::default();
        let mut seen = Vec::new();
        let r = run(&source, &mut clock, &mut |k| seen.push(k)).unwrap();
        assert_eq!(seen, [0, 1, 2, 3]);
        assert_eq!(clock.predicted, [1, 3]);
        assert_eq!(r.out, [(0.0, 0), (0.5, 1), (0.5, 2), (1.0, 3)]);
        assert_eq!(r.times.repeats, 1);
        assert_eq!(r.times.first_repeat, Some((1.5, 2)));
        assert_eq!(long_steps(&source, 5.0), None);
        // Steps 0.25, 1, 0.25, 1, 0.25 and a repeat: median 0.25, so the two steps of 1 s are
        // long, the later one counts as the longest.
        let gaps = At(vec![0.0, 0.25, 1.25, 1.5, 2.5, 2.75, 2.75]);
        assert_eq!(long_steps(&gaps, 3.0), Some((2, (1.0, 1.5))));
        assert_eq!(long_steps(&gaps, 5.0), None);
    }

    #[test]
    fn a_failing_step_ends_the_run() {
        let source = At(vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0]);
        let mut clock = Clock::default();
        let e = run(&source, &mut clock, &mut |_| {}).unwrap_err();
        assert_eq!(e, "stop");
        // Events 1 to 4 were predicted to; event 5 was never reached.
        assert_eq!(clock.predicted, [1, 2, 3, 4]);
    }

    #[test]
    fn an_empty_or_single_source_predicts_nothing() {
        for times in [vec![], vec![3.0]] {
            let source = At(times);
            let mut clock = Clock::default();
            let r = run(&source, &mut clock, &mut |_| {}).unwrap();
            assert_eq!(r.out.len(), source.len());
            assert!(clock.predicted.is_empty());
            assert_eq!(r.times, Times::default());
            assert_eq!(long_steps(&source, 1.0), None);
        }
    }

    /// A source and a step used through references, as callers that keep them do.
    #[test]
    fn references_are_sources_and_steps() {
        let source = At(vec![0.0, 2.0]);
        let mut clock = Clock::default();
        let r = run(&&source, &mut &mut clock, &mut |_| {}).unwrap();
        assert_eq!(r.out, [(0.0, 0), (2.0, 1)]);
    }
}

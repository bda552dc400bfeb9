//! The run loop of the program: a filter over time-ordered events, whichever the model.
//!
//! A [`Source`] is the events in time order (the rows of a CSV log, the rows of a BROAD trial,
//! the epochs of a RINEX observation file) with their times; a [`Step`] is what one model does
//! with them. [`run`] goes through the events once: at each event after the first it predicts
//! the filter over the time since the previous event when that time is positive (and notes the
//! event as a repeated time otherwise), then fuses the event's measurements, and records the
//! row the step returns. What it saw of the time stamps ([`Times`]: repeated times with the
//! first) and the long steps of a source ([`long_steps`]) are there for the end-of-run report
//! of suspicious input.
//!
//! `estimator run` (every registered model, through [`crate::registry::each_row`]),
//! `estimator ahrs` and `estimator gnss` run through it. `estimator gnss-ins` does not yet: its
//! loop is `estimator_models::gnss_ins::run`, which the book and the models' tests call too and
//! which cannot call this crate (the crate depends on the models); it can come here once this
//! loop lives in a crate both use, with a source of the IMU samples and GNSS epochs merged in
//! time order whose intervals keep that loop's clock (a GNSS epoch within 1 ns of the filter's
//! time is fused without a prediction and leaves the clock where it was).

use crate::CliError;

/// Events in time order, by index.
pub(crate) trait Source {
    /// The number of events.
    fn len(&self) -> usize;
    /// The time of event `k` (s), for the report.
    fn time(&self, k: usize) -> f64;
    /// The time from event `k − 1` to event `k` (s), `k ≥ 1`: by default the difference of
    /// their times; a source whose time stamps are not plain seconds gives its own.
    fn interval(&self, k: usize) -> f64 {
        self.time(k) - self.time(k - 1)
    }
}

/// The steps of `source` longer than `factor` times the median step (the upper median of the
/// positive steps): how many, and the longest with the time it starts at (the last of equal
/// ones); `None` without any.
pub(crate) fn long_steps(
    source: &(impl Source + ?Sized),
    factor: f64,
) -> Option<(usize, (f64, f64))> {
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
pub(crate) trait Step {
    /// The row recorded after each event.
    type Out;
    /// Predicts from event `k − 1` to event `k`, `dt > 0` apart.
    fn predict(&mut self, k: usize, dt: f64) -> Result<(), CliError>;
    /// Fuses event `k`'s measurements (at the first event, whatever starts the filter) and
    /// returns the row to record.
    fn fuse(&mut self, k: usize) -> Result<Self::Out, CliError>;
}

/// What [`run`] saw of the time stamps.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct Times {
    /// Events whose time is not after the previous event's (no prediction before them).
    pub repeats: usize,
    /// The first of them: its time (s) and index.
    pub first_repeat: Option<(f64, usize)>,
}

/// A finished run: the row of every event, and the time stamps' report.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Run<O> {
    /// One row per event, in order.
    pub out: Vec<O>,
    /// What the time stamps looked like.
    pub times: Times,
}

/// Runs `step` over the events of `source` (see the [module](self)); `progress` is called with
/// each event's index first. The first error of a step ends the run.
pub(crate) fn run<S: Step>(
    source: &(impl Source + ?Sized),
    step: &mut S,
    progress: &mut dyn FnMut(usize),
) -> Result<Run<S::Out>, CliError> {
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
        fn predict(&mut self, k: usize, dt: f64) -> Result<(), CliError> {
            self.t += dt;
            self.predicted.push(k);
            Ok(())
        }
        fn fuse(&mut self, k: usize) -> Result<(f64, usize), CliError> {
            if k == 4 {
                return Err(CliError::Run("stop".into()));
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
        let e = run(&source, &mut Clock::default(), &mut |_| {}).unwrap_err();
        assert_eq!(e.to_string(), "stop");
    }
}

//! The loosely coupled run over a log: alignment, the IMU steps with the GNSS epochs fused at
//! their own times, the constraints, the RTS smoother's backward pass, and the warnings.

use estimator_core::gating::Gate;
use estimator_core::nalgebra::{Matrix2, Matrix3, SVector, UnitQuaternion, Vector2, Vector3};

use super::config::RunConfig;
use super::diagnostics::{lever_arm_from_accelerations, LeverFromData};
use super::filter::{constraints, corrected, output_of, Counts, Filter, Output, RunError};
use super::frame::{euler_to_ctm, percentile};
use super::noise::median_interval;
use super::read::{GnssEpoch, ImuSample};
use crate::strapdown::{coarse_level, error_state, heading_from_velocity, Ins, Nominal, Switches};
use estimator_core::run_loop::{self, Source, Step};

/// A finished run: the real-time output and, if recorded, the smoothed one.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// The filter's output at every IMU epoch from the first to the last GNSS epoch.
    pub output: Vec<Output>,
    /// The RTS-smoothed output at the same epochs, if [`RunConfig::smooth`].
    pub smoothed: Option<Vec<Output>>,
    /// The update counts.
    pub counts: Counts,
    /// The time of the heading alignment (s), if it happened.
    pub aligned_at: Option<f64>,
    /// The final nominal state.
    pub last: Nominal,
    /// What looked wrong, each with its evidence: a body frame far from level at rest (a
    /// wrong IMU-to-body rotation), GNSS innovations inconsistent over whole windows (a wrong
    /// rotation, lever arm or time offset), the heading away from the course in motion, runs of
    /// rejected fixes, gaps in the IMU's time stamps.
    pub warnings: Vec<String>,
    /// The mean NIS of the GNSS position updates per [`RunConfig::consistency_window`] after
    /// the heading alignment: (window start, mean NIS, fixes), over the fixes fused or gated
    /// (not the withheld ones).
    pub nis_windows: Vec<(f64, f64, usize)>,
    /// The median of yaw − GNSS course (rad) over the epochs after the alignment whose course
    /// is known to 2°, and their number; NaN without any.
    pub yaw_minus_course: (f64, usize),
    /// The lever arm from the accelerations ([`lever_arm_from_accelerations`], from 10 s after
    /// the alignment, outside the outages), if the data give one.
    pub lever_from_data: Option<LeverFromData>,
}

/// Runs the loosely coupled filter over a log.
///
/// - The IMU time is `t_gps_s` + [`RunConfig::time_offset`]; samples are rotated to the body
///   frame by [`RunConfig::c_bi`]; a sample is held over the interval to the next one, whatever
///   its length (irregular sampling); IMU samples before the first GNSS epoch are skipped.
/// - Alignment: roll and pitch by [`coarse_level`] from the mean of the first
///   `level_samples` (at rest), the gyro bias from their mean rate minus the Earth rate, the
///   position of the last GNSS epoch at or before the first IMU sample; the heading is the
///   given one ([`RunConfig::heading`]) or, unobservable at rest, starts at 0 with a large σ
///   and is set from the GNSS velocity ([`heading_from_velocity`]) at the first fixed epoch
///   whose course is known to [`RunConfig::align_course_sigma`], the position and velocity
///   restarted from that fix ([`Ins::reset_to_fix`]).
/// - GNSS: each epoch is fused at its own time (the IMU step is split there), position then
///   velocity, behind the gate; epochs in the outages are withheld.
/// - Output at every IMU epoch (after the updates at or before it) from the first to the last
///   GNSS epoch.
/// - The IMU samples and GNSS epochs go through [the run loop](estimator_core::run_loop) as
///   one stream of events in time order, each with the interval the filter is predicted over
///   before it (a GNSS epoch within 1 ns of the filter's clock is fused without a prediction).
pub fn run(imu: &[ImuSample], gnss: &[GnssEpoch], cfg: &RunConfig) -> Result<Run, RunError> {
    let n_level = cfg.level_samples.max(1);
    let t_ref = imu.first().map_or(0.0, |s| s.t);
    let t_imu = |s: &ImuSample| s.t + cfg.time_offset + cfg.time_drift * (s.t - t_ref);
    let skip = gnss
        .first()
        .map_or(0, |g| imu.partition_point(|s| t_imu(s) < g.t));
    let imu = &imu[skip..];
    if imu.len() < n_level + 2 || gnss.is_empty() {
        return Err(RunError::Data(format!(
            "{} IMU samples from the first GNSS epoch on and {} GNSS epochs: too few (levelling \
             takes {n_level})",
            imu.len(),
            gnss.len()
        )));
    }
    let mut warnings = Vec::new();
    let C_bi = cfg.c_bi;
    let body = |s: &ImuSample| (C_bi * s.f, C_bi * s.w);
    let t0 = t_imu(&imu[0]);
    let i_start = gnss.partition_point(|g| g.t <= t0);
    let Some(g0) = i_start.checked_sub(1).map(|i| &gnss[i]) else {
        return Err(RunError::Data(
            "no GNSS epoch at or before the first IMU sample".into(),
        ));
    };
    // Coarse levelling.
    let (mut f_mean, mut w_mean) = (Vector3::zeros(), Vector3::zeros());
    for s in &imu[..n_level] {
        let (f, w) = body(s);
        f_mean += f;
        w_mean += w;
    }
    f_mean /= n_level as f64;
    w_mean /= n_level as f64;
    let f_sd = (imu[..n_level]
        .iter()
        .map(|s| (body(s).0 - f_mean).norm_squared())
        .sum::<f64>()
        / (3 * n_level.max(2) - 3) as f64)
        .sqrt();
    let (roll, pitch) = coarse_level(&f_mean);
    let level_span = (
        t_imu(&imu[0]) - gnss[0].t,
        t_imu(&imu[n_level - 1]) - gnss[0].t,
    );
    if roll.abs() > 30f64.to_radians() || pitch.abs() > 30f64.to_radians() {
        warnings.push(format!(
            "the IMU-to-body rotation looks wrong: levelling on the samples at {:.2}–{:.2} s \
             puts the body frame at roll {:.1}°, pitch {:.1}° (mean specific force in body axes \
             ({:.2}, {:.2}, {:.2}) m/s²; a body frame forward-right-down at rest reads about \
             (0, 0, −9.8)); check [imu] to_body_euler_deg",
            level_span.0,
            level_span.1,
            roll.to_degrees(),
            pitch.to_degrees(),
            f_mean.x,
            f_mean.y,
            f_mean.z
        ));
    }
    if f_sd > 0.5 {
        warnings.push(format!(
            "not at rest while levelling: the specific force over the samples at {:.2}–{:.2} s \
             varies by {f_sd:.2} m/s² per axis (RMS; at rest a few 0.1 m/s² of vibration), so \
             the initial roll, pitch and gyro bias are off; start the log at rest or set \
             [init] level_samples smaller",
            level_span.0, level_span.1
        ));
    }
    let yaw0 = cfg.heading.unwrap_or(0.0);
    let q = UnitQuaternion::from_euler_angles(roll, pitch, yaw0);
    let earth_b = q.inverse() * error_state::earth_rate(g0.lla.x);
    let start = Nominal {
        q,
        bg: w_mean - earth_b,
        ..Nominal::at_rest(g0.lla.x, g0.lla.y, g0.lla.z)
    };
    let [sp, sv, st, sh, sa, sg] = cfg.initial;
    let sh = if cfg.heading.is_some() {
        st.max(cfg.align_sigma)
    } else {
        sh
    };
    let mut sig = Ins::initial_sigmas(sp, sv, st, sh, sa, sg);
    sig[2] = 2.0 * sp;
    let ins = Ins::new(start, sig, cfg.noise, Switches::ALL)?;
    let gate = cfg.gate.map(Gate::new).transpose()?;
    let mut filt = Filter {
        ins,
        cfg,
        gate,
        steps: Vec::new(),
        counts: Counts::default(),
        rejected_in_row: 0,
        t: t0,
        dv: std::collections::VecDeque::new(),
        nis: Vec::new(),
        nis_velocity: Vec::new(),
        aligned: cfg.heading.is_some(),
        longest_rejected: (0, f64::NAN),
        run_start: f64::NAN,
    };
    if cfg.smooth {
        filt.steps.reserve(imu.len() + gnss.len());
    }
    let t_end = gnss[gnss.len() - 1].t;
    let timeline = Timeline::new(imu, gnss, i_start, t_end, &t_imu);
    let mut step = Steps {
        events: &timeline.events,
        imu,
        gnss,
        cfg,
        t_ref,
        t_end,
        g_local: error_state::gravity(g0.lla.x, g0.lla.z),
        filt,
        k: 0,
        out: Vec::with_capacity(imu.len()),
        record: Vec::new(),
        aligned_at: cfg.heading.map(|_| gnss[i_start - 1].t),
        at_rest: 0,
        yaw_course: Vec::new(),
    };
    run_loop::run(&timeline, &mut step, &mut |_| {})?;
    let Steps {
        filt,
        out,
        record,
        aligned_at,
        yaw_course,
        ..
    } = step;
    // ANCHOR: real_gnss_ins_smoother
    let smoothed = cfg.smooth.then(|| {
        // Backward pass over the predict steps; e is the smoothed error after step j.
        let mut e_at = vec![SVector::<f64, 15>::zeros(); filt.steps.len() + 1];
        for j in (0..filt.steps.len()).rev() {
            let s = &filt.steps[j];
            e_at[j] = s.C * (s.correction + e_at[j + 1]);
        }
        record
            .iter()
            .zip(&out)
            .map(|((n, w, j), o)| output_of(&corrected(n, &e_at[*j]), w, &cfg.lever, o.t, None))
            .collect()
    });
    // ANCHOR_END: real_gnss_ins_smoother
    // What looked wrong.
    let t_first = gnss[0].t;
    let window = cfg.consistency_window;
    let windows_of = |log: &[(f64, f64)]| {
        let mut windows: Vec<(f64, f64, usize)> = Vec::new();
        let Some(a) = aligned_at.filter(|_| window > 0.0) else {
            return windows;
        };
        let mut w0 = a;
        let mut acc = (0.0, 0usize);
        for &(t, nis) in log.iter().filter(|(t, _)| *t > a) {
            while t >= w0 + window {
                if acc.1 > 0 {
                    windows.push((w0, acc.0 / acc.1 as f64, acc.1));
                }
                acc = (0.0, 0);
                w0 += window;
            }
            acc.0 += nis;
            acc.1 += 1;
        }
        if acc.1 >= 10 {
            windows.push((w0, acc.0 / acc.1 as f64, acc.1));
        }
        windows
    };
    // The mean of n χ²(3) values is χ²(3n)/n: its 99.9 % quantile.
    let bound =
        |n: usize| estimator_core::chi2::quantile(3 * n, 0.999).map_or(f64::NAN, |q| q / n as f64);
    let nis_windows = windows_of(&filt.nis);
    for (what, windows) in [
        ("positions", &nis_windows),
        ("velocities", &windows_of(&filt.nis_velocity)),
    ] {
        let outside: Vec<&(f64, f64, usize)> =
            windows.iter().filter(|(_, m, n)| *m > bound(*n)).collect();
        let total: usize = windows.iter().map(|w| w.2).sum();
        let pooled = windows.iter().map(|w| w.1 * w.2 as f64).sum::<f64>() / total.max(1) as f64;
        if !windows.is_empty() && outside.len() * 4 > windows.len() && pooled > bound(total) {
            let worst = outside
                .iter()
                .max_by(|a, b| a.1.total_cmp(&b.1))
                .expect("not empty");
            warnings.push(format!(
                "the GNSS {what} do not fit the inertial solution: their mean NIS is {pooled:.2} \
                 over the {total} after the alignment (99.9 % bound {:.2}, 3 degrees of \
                 freedom), and above its bound (about {:.2}) in {} of {} windows of {window} s, \
                 first at {:.1} s, worst {:.1} at {:.1} s; a wrong IMU-to-body rotation, lever \
                 arm or time offset does this, and so do GNSS σ far too small",
                bound(total),
                bound(worst.2),
                outside.len(),
                windows.len(),
                outside[0].0 - t_first,
                worst.1,
                worst.0 - t_first
            ));
        }
    }
    let samples: Vec<(f64, Vector3<f64>, Vector3<f64>)> = imu
        .iter()
        .map(|s| {
            let (f, w) = body(s);
            (t_imu(s), f, w)
        })
        .collect();
    let attitude = |t: f64| {
        let j = out.partition_point(|o| o.t < t);
        let o = out.get(j.min(out.len().saturating_sub(1)))?;
        let a = o.attitude;
        Some(euler_to_ctm(a.x, a.y, a.z).transpose())
    };
    let lever_from_data = aligned_at.and_then(|a| {
        lever_arm_from_accelerations(&samples, &attitude, gnss, &cfg.outages, a + 10.0)
    });
    if let Some(l) = &lever_from_data {
        let off = l.lever - cfg.lever;
        // 5 σ on an axis: with a right lever arm, about one log in a million warns.
        if (0..3).any(|i| off[i].abs() > 5.0 * l.sigma[i]) {
            warnings.push(format!(
                "the lever arm looks wrong: the antenna's accelerations over {} GNSS epochs put \
                 it at {l} from the IMU (forward, right, down), not at the ({:+.3}, {:+.3}, \
                 {:+.3}) m of [gnss] lever_arm_m (with the time offset estimated, an arm wrong \
                 along the forward axis moves the offset instead: give time_offset_s to check \
                 it)",
                l.epochs, cfg.lever.x, cfg.lever.y, cfg.lever.z
            ));
        }
    }
    let yaw_minus_course = (percentile(&yaw_course, 50.0), yaw_course.len());
    if yaw_course.len() >= 20 && yaw_minus_course.0.abs() > 5f64.to_radians() {
        warnings.push(format!(
            "the body's forward axis is not along the direction of travel: the median of yaw − \
             GNSS course is {:+.1}° over {} epochs in motion after the alignment; a wrong yaw in \
             the IMU-to-body rotation does this (a vehicle or walker moves forward)",
            yaw_minus_course.0.to_degrees(),
            yaw_minus_course.1
        ));
    }
    if filt.longest_rejected.0 >= 5 {
        warnings.push(format!(
            "{} GNSS positions rejected by the gate ({} fused anyway after {} in a row); the \
             longest run is {} from {:.2} s",
            filt.counts.position_rejected,
            filt.counts.position_forced,
            cfg.gate_lockout.saturating_add(1),
            filt.longest_rejected.0,
            filt.longest_rejected.1 - t_first
        ));
    }
    if aligned_at.is_none() {
        warnings.push(format!(
            "the heading was never aligned: no fixed GNSS epoch had its course known to {:.1}°; \
             the heading stayed at its initial guess (give [init] heading_deg if it is known)",
            cfg.align_course_sigma.to_degrees()
        ));
    }
    let dt_med = median_interval(imu);
    let gaps: Vec<usize> = (1..imu.len())
        .filter(|&k| imu[k].t - imu[k - 1].t > 5.0 * dt_med)
        .collect();
    if let Some(&k) = gaps.first() {
        warnings.push(format!(
            "{} gaps in the IMU time stamps longer than 5 × the median interval {:.4} s; the \
             first {:.3} s long at {:.3} s (the sample before it is held over the gap)",
            gaps.len(),
            dt_med,
            imu[k].t - imu[k - 1].t,
            t_imu(&imu[k - 1]) - t_first
        ));
    }
    Ok(Run {
        output: out,
        smoothed,
        counts: filt.counts,
        aligned_at,
        last: *filt.ins.nominal(),
        warnings,
        nis_windows,
        yaw_minus_course,
        lever_from_data,
    })
}

/// An event of the run, by index: an IMU sample or a GNSS epoch.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Event {
    Imu(usize),
    Gnss(usize),
}

/// The events of [`run`] in time order, with the time the filter is predicted over before
/// each: the IMU samples from the first (at the filter's start) while the step from one begins
/// by the last GNSS epoch, and within the step from sample k to k + 1 the GNSS epochs after
/// sample k up to and including k + 1's time (fused before the constraints at k + 1). The
/// filter's clock goes to each event more than 1 ns after it, predicted with sample k's
/// reading; an event within 1 ns is fused without a prediction (interval 0), and the clock
/// stays where it was, except that it is at each IMU sample's time after it.
struct Timeline {
    /// (event, its time (s), the interval predicted over before it (s)).
    events: Vec<(Event, f64, f64)>,
}

impl Timeline {
    fn new(
        imu: &[ImuSample],
        gnss: &[GnssEpoch],
        i_start: usize,
        t_end: f64,
        t_imu: &dyn Fn(&ImuSample) -> f64,
    ) -> Timeline {
        let mut events = Vec::with_capacity(imu.len() + gnss.len());
        let mut next_gnss = i_start;
        let piece = |t: f64, tc: &mut f64| {
            if t - *tc > 1e-9 {
                let dt = t - *tc;
                *tc = t;
                dt
            } else {
                0.0
            }
        };
        for k in 0..imu.len() - 1 {
            let (tk, tk1) = (t_imu(&imu[k]), t_imu(&imu[k + 1]));
            if tk > t_end {
                break;
            }
            if k == 0 {
                events.push((Event::Imu(0), tk, 0.0));
            }
            let mut tc = tk;
            while next_gnss < gnss.len() && gnss[next_gnss].t <= tk1 {
                let t = gnss[next_gnss].t;
                events.push((Event::Gnss(next_gnss), t, piece(t, &mut tc)));
                next_gnss += 1;
            }
            events.push((Event::Imu(k + 1), tk1, piece(tk1, &mut tc)));
        }
        Timeline { events }
    }
}

impl Source for Timeline {
    fn len(&self) -> usize {
        self.events.len()
    }

    fn time(&self, k: usize) -> f64 {
        self.events[k].1
    }

    fn interval(&self, k: usize) -> f64 {
        self.events[k].2
    }
}

/// The filter's step over the [`Timeline`]: a prediction with the reading of the last IMU
/// sample; at a GNSS epoch, withheld in an outage, the heading alignment from its course, or
/// its fusion; at an IMU sample, the constraints (ZUPT, NHC) with that sample and the output.
struct Steps<'a> {
    events: &'a [(Event, f64, f64)],
    imu: &'a [ImuSample],
    gnss: &'a [GnssEpoch],
    cfg: &'a RunConfig,
    t_ref: f64,
    t_end: f64,
    g_local: f64,
    filt: Filter<'a>,
    /// The last IMU sample fused: its reading is held until the next.
    k: usize,
    out: Vec<Output>,
    /// Per output: (the filter's nominal state, its body rate, the number of predict steps).
    record: Vec<(Nominal, Vector3<f64>, usize)>,
    aligned_at: Option<f64>,
    at_rest: usize,
    /// (yaw − course) at the epochs after the alignment whose course is known to 2°.
    yaw_course: Vec<f64>,
}

impl Steps<'_> {
    fn body(&self, s: &ImuSample) -> (Vector3<f64>, Vector3<f64>) {
        (self.cfg.c_bi * s.f, self.cfg.c_bi * s.w)
    }

    fn t_imu(&self, s: &ImuSample) -> f64 {
        s.t + self.cfg.time_offset + self.cfg.time_drift * (s.t - self.t_ref)
    }

    fn emit(&mut self, t: f64) {
        let filt = &self.filt;
        let n = *filt.ins.nominal();
        let w = filt.ins.body_rate();
        self.out.push(output_of(
            &n,
            &w,
            &self.cfg.lever,
            t,
            Some(filt.ins.covariance()),
        ));
        if self.cfg.smooth {
            self.record.push((n, w, filt.steps.len()));
        }
    }

    fn gnss_epoch(&mut self, j: usize) -> Result<(), RunError> {
        let (cfg, g) = (self.cfg, &self.gnss[j]);
        let filt = &mut self.filt;
        let sv = (0.5 * (g.sdv.x * g.sdv.x + g.sdv.y * g.sdv.y)).sqrt();
        let course_sigma = sv.max(1e-3) / g.velocity.xy().norm();
        if cfg.outages.iter().any(|o| o.t_a < g.t && g.t < o.t_b) {
            filt.counts.withheld += 1;
        } else if self.aligned_at.is_none() && g.q == 1 && course_sigma < cfg.align_course_sigma {
            // The course is observable: the heading from it, and the position and
            // velocity afresh from this fix (integrated along a wrong heading before).
            let psi = heading_from_velocity(&g.velocity);
            filt.ins
                .set_heading(psi, cfg.align_sigma.max(course_sigma))?;
            let fix = crate::strapdown::Fix {
                lla: g.lla,
                velocity: g.velocity,
                position_std: g.sd,
                velocity_std: sv,
            };
            filt.ins.reset_to_fix(&fix, &cfg.lever)?;
            self.aligned_at = Some(g.t);
            filt.aligned = true;
        } else {
            filt.gnss(g)?;
            if self.aligned_at.is_some() && course_sigma < 2f64.to_radians() {
                let yaw = filt.ins.nominal().q.euler_angles().2;
                self.yaw_course.push(estimator_core::wrap_angle(
                    yaw - heading_from_velocity(&g.velocity),
                ));
            }
        }
        Ok(())
    }

    #[allow(non_snake_case)]
    fn imu_sample(&mut self, k1: usize) -> Result<(), RunError> {
        let cfg = self.cfg;
        // Constraints with the sample at the new epoch.
        let (f1, w1) = self.body(&self.imu[k1]);
        let filt = &mut self.filt;
        let wc = w1 - filt.ins.nominal().bg;
        if let Some(z) = &cfg.zupt {
            let still = (f1.norm() - self.g_local).abs() < z.accel && wc.norm() < z.rate;
            self.at_rest = if still { self.at_rest + 1 } else { 0 };
            let at_rest = self.at_rest;
            if at_rest >= z.window && (at_rest - z.window).is_multiple_of(z.every.max(1)) {
                let before = *filt.ins.nominal();
                let Rv = Matrix3::identity() * z.velocity_sigma.powi(2);
                filt.ins
                    .update_velocity(&Vector3::zeros(), &Rv, &Vector3::zeros(), None)?;
                let n = *filt.ins.nominal();
                let earth = n.q.inverse() * error_state::earth_rate(n.lat);
                let zr = w1 - n.bg - earth;
                let Rr = Matrix3::identity() * z.rate_sigma.powi(2);
                filt.ins
                    .update_with(&constraints::ZeroRate, &zr, &(), &Rr, None)?;
                filt.note(&before);
                filt.counts.zupt += 1;
            }
        }
        // ANCHOR: real_gnss_ins_nhc
        if let Some(c) = &cfg.nhc {
            if self.aligned_at.is_some() && k1.is_multiple_of(c.every.max(1)) {
                let before = *filt.ins.nominal();
                let n = *filt.ins.nominal();
                let s = c.sigma + c.per_rate * wc.norm();
                let params = constraints::NhcParams {
                    ct: n.rotation().transpose(),
                    v: n.v,
                };
                let R = Matrix2::identity() * s * s;
                filt.ins
                    .update_with(&constraints::Nhc, &Vector2::zeros(), &params, &R, None)?;
                filt.note(&before);
                filt.counts.nhc += 1;
            }
        }
        // ANCHOR_END: real_gnss_ins_nhc
        let tk1 = self.t_imu(&self.imu[k1]);
        if tk1 <= self.t_end {
            self.emit(tk1);
        }
        Ok(())
    }
}

impl<'a> Step for Steps<'a> {
    type Out = ();
    type Error = RunError;

    fn predict(&mut self, _: usize, dt: f64) -> Result<(), RunError> {
        let (f, w) = self.body(&self.imu[self.k]);
        self.filt.predict(&f, &w, dt)
    }

    fn fuse(&mut self, e: usize) -> Result<(), RunError> {
        match self.events[e].0 {
            Event::Imu(0) => {
                let t0 = self.t_imu(&self.imu[0]);
                self.emit(t0);
            }
            Event::Imu(k1) => {
                self.imu_sample(k1)?;
                self.k = k1;
            }
            Event::Gnss(j) => self.gnss_epoch(j)?,
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn imu_at(t: f64) -> ImuSample {
        ImuSample {
            t,
            f: Vector3::zeros(),
            w: Vector3::zeros(),
        }
    }

    fn gnss_at(t: f64) -> GnssEpoch {
        GnssEpoch {
            t,
            lla: Vector3::zeros(),
            q: 1,
            ns: 8,
            sd: Vector3::zeros(),
            velocity: Vector3::zeros(),
            sdv: Vector3::zeros(),
        }
    }

    /// The events and intervals of the run's clock: a GNSS epoch inside a step splits it, one
    /// at an IMU sample's time comes before that sample, one within 1 ns of the clock is
    /// fused without a prediction (and the clock stays), epochs at or before the first sample
    /// and IMU steps that begin after the last epoch are not on the timeline.
    #[test]
    fn the_timeline_keeps_the_clock_of_the_loop() {
        let imu: Vec<ImuSample> = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0].map(imu_at).to_vec();
        let gnss: Vec<GnssEpoch> = [-1.0, 0.0, 0.25, 1.0, 2.0 + 5e-10, 2.5, 3.5]
            .map(gnss_at)
            .to_vec();
        let i_start = gnss.partition_point(|g| g.t <= 0.0);
        assert_eq!(i_start, 2);
        let t_end = gnss[gnss.len() - 1].t;
        let line = Timeline::new(&imu, &gnss, i_start, t_end, &|s: &ImuSample| s.t);
        let events: Vec<(Event, f64)> = line.events.iter().map(|e| (e.0, e.2)).collect();
        use Event::{Gnss, Imu};
        assert_eq!(
            events,
            [
                (Imu(0), 0.0),
                (Gnss(2), 0.25),
                (Gnss(3), 0.75),
                (Imu(1), 0.0),
                (Imu(2), 1.0),
                (Gnss(4), 0.0),
                (Gnss(5), 0.5),
                (Imu(3), 0.5),
                (Gnss(6), 0.5),
                (Imu(4), 0.5),
            ]
        );
        assert_eq!(line.len(), events.len());
        assert_eq!(line.time(5), 2.0 + 5e-10);
        // The piece after the epoch within 1 ns starts at the IMU sample, not at the epoch.
        assert_eq!(line.interval(6), 2.5 - 2.0);
    }
}

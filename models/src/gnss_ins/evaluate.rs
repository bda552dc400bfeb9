//! The README's evaluation of an output: the antenna's NED error against the GNSS solution,
//! end-of-outage errors and 95th percentiles per axis, and the outage table.

use estimator_core::nalgebra::Vector3;

use super::filter::Output;
use super::frame::{percentile, LocalNed};
use super::outage::Outage;
use super::read::GnssEpoch;

/// The errors at the end of one outage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutageError {
    /// The outage.
    pub outage: Outage,
    /// The end-of-outage epoch: the last output epoch before `t_b`.
    pub end_t: f64,
    /// Its error, fused − GNSS, NED (m).
    pub end: Vector3<f64>,
    /// Its horizontal error (m).
    pub end_horizontal: f64,
    /// The largest horizontal error over the outage epochs (m).
    pub max_horizontal: f64,
    /// The largest vertical error over the outage epochs (m).
    pub max_vertical: f64,
}

/// The README's evaluation of an output.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// Per outage.
    pub outages: Vec<OutageError>,
    /// Mean end-of-outage horizontal error (m; NaN without outages).
    pub mean_end_horizontal: f64,
    /// Mean end-of-outage vertical error (m).
    pub mean_end_vertical: f64,
    /// 95th percentile of |error| N, E, D over all evaluated epochs (m).
    pub p95_all: Vector3<f64>,
    /// … over the outage epochs (NaN without outages).
    pub p95_outage: Vector3<f64>,
    /// … over the other epochs.
    pub p95_rest: Vector3<f64>,
    /// The number of evaluated epochs.
    pub epochs: usize,
}

impl Evaluation {
    /// The largest end-of-outage horizontal error (m); NaN without outages.
    pub fn max_end_horizontal(&self) -> f64 {
        self.outages
            .iter()
            .map(|o| o.end_horizontal)
            .fold(f64::NAN, f64::max)
    }

    /// The outages as a text table, times in s after `t0` (its start t_a, end t_b and the
    /// epoch scored), errors in m, and a last line with the mean and max; empty without
    /// outages.
    pub fn outage_table(&self, t0: f64) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        if self.outages.is_empty() {
            return s;
        }
        s.push_str("   #   start     end  scored      dN      dE      dD   horiz  max-h  max-v\n");
        for (i, o) in self.outages.iter().enumerate() {
            let _ = writeln!(
                s,
                "  {:2} {:7.2} {:7.2} {:7.2} {:7.2} {:7.2} {:7.2} {:7.2} {:6.2} {:6.2}",
                i + 1,
                o.outage.t_a - t0,
                o.outage.t_b - t0,
                o.end_t - t0,
                o.end.x,
                o.end.y,
                o.end.z,
                o.end_horizontal,
                o.max_horizontal,
                o.max_vertical
            );
        }
        let _ = writeln!(
            s,
            "  end-of-outage horizontal mean {:.3} m, max {:.3} m; vertical mean {:.3} m",
            self.mean_end_horizontal,
            self.max_end_horizontal(),
            self.mean_end_vertical
        );
        s
    }
}

/// Evaluates `output` as the README does: truth is the GNSS solution (all epochs, also the
/// withheld ones) in NED about the first GNSS epoch, interpolated linearly to each output
/// epoch (epochs outside the GNSS span are dropped); outage epochs have t_a < t < t_b.
pub fn evaluate(output: &[Output], gnss: &[GnssEpoch], outages: &[Outage]) -> Evaluation {
    let Some(first) = gnss.first() else {
        return Evaluation {
            outages: Vec::new(),
            mean_end_horizontal: f64::NAN,
            mean_end_vertical: f64::NAN,
            p95_all: Vector3::repeat(f64::NAN),
            p95_outage: Vector3::repeat(f64::NAN),
            p95_rest: Vector3::repeat(f64::NAN),
            epochs: 0,
        };
    };
    let frame = LocalNed::new(&first.lla);
    let truth: Vec<Vector3<f64>> = gnss.iter().map(|g| frame.ned(&g.lla)).collect();
    let mut errors: Vec<(f64, Vector3<f64>)> = Vec::with_capacity(output.len());
    for o in output {
        let i = gnss.partition_point(|g| g.t <= o.t);
        if i == 0 || (i == gnss.len() && o.t > gnss[i - 1].t) {
            continue;
        }
        let x = if i == gnss.len() {
            truth[i - 1]
        } else {
            let s = (o.t - gnss[i - 1].t) / (gnss[i].t - gnss[i - 1].t);
            truth[i - 1] + (truth[i] - truth[i - 1]) * s
        };
        errors.push((o.t, frame.ned(&o.lla) - x));
    }
    let in_outage = |t: f64| outages.iter().any(|o| o.t_a < t && t < o.t_b);
    let mut per = Vec::new();
    for o in outages {
        let inside: Vec<&(f64, Vector3<f64>)> = errors
            .iter()
            .filter(|(t, _)| o.t_a < *t && *t < o.t_b)
            .collect();
        let Some(&&(end_t, end)) = inside.last() else {
            continue;
        };
        per.push(OutageError {
            outage: *o,
            end_t,
            end,
            end_horizontal: end.xy().norm(),
            max_horizontal: inside
                .iter()
                .map(|(_, e)| e.xy().norm())
                .fold(0.0, f64::max),
            max_vertical: inside.iter().map(|(_, e)| e.z.abs()).fold(0.0, f64::max),
        });
    }
    let p95 = |sel: &dyn Fn(f64) -> bool| {
        Vector3::from_fn(|a, _| {
            let v: Vec<f64> = errors
                .iter()
                .filter(|(t, _)| sel(*t))
                .map(|(_, e)| e[a].abs())
                .collect();
            percentile(&v, 95.0)
        })
    };
    let mean = |f: &dyn Fn(&OutageError) -> f64| {
        if per.is_empty() {
            f64::NAN
        } else {
            per.iter().map(f).sum::<f64>() / per.len() as f64
        }
    };
    Evaluation {
        mean_end_horizontal: mean(&|o| o.end_horizontal),
        mean_end_vertical: mean(&|o| o.end.z.abs()),
        p95_all: p95(&|_| true),
        p95_outage: p95(&in_outage),
        p95_rest: p95(&|t| !in_outage(t)),
        epochs: errors.len(),
        outages: per,
    }
}

//! Simulated outages: the GNSS epochs withheld from the run, from windows in seconds.

use super::read::GnssEpoch;

/// A simulated outage: the GNSS epochs strictly between `t_a` (the last used before) and `t_b`
/// (the first used after) are withheld. Times as in the files (continuous GPS seconds).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outage {
    /// The last GNSS epoch used before the outage.
    pub t_a: f64,
    /// The first GNSS epoch used after it.
    pub t_b: f64,
    /// The number of epochs withheld.
    pub withheld: usize,
}

/// Resolves outage windows given in seconds after the first GNSS epoch: the GNSS epochs with
/// `start` ≤ t − t₀ < `end` of a window are withheld; the outage runs from the last epoch used
/// before them (`t_a`) to the first used after (`t_b`). With the windows of the drive-0708
/// README (40–55 s, 85–100 s, …) this gives its eleven outages of 60 epochs each, t_a 15.25 s
/// before t_b. Fails, naming the window, where a window is not finite or empty (end ≤ start),
/// holds no GNSS epoch, overlaps the one before it, or has no epoch after it (an outage must
/// end with GNSS back to be evaluated).
pub fn outages_from_windows(
    gnss: &[GnssEpoch],
    windows: &[(f64, f64)],
) -> Result<Vec<Outage>, String> {
    let Some(first) = gnss.first() else {
        return Err("no GNSS epochs".into());
    };
    let t0 = first.t;
    let mut out: Vec<Outage> = Vec::with_capacity(windows.len());
    for (k, &(a, b)) in windows.iter().enumerate() {
        let name = format!("outage {} [{a}, {b}) s", k + 1);
        if !(a.is_finite() && b.is_finite() && b > a) {
            return Err(format!(
                "{name}: the end must be finite and after the start"
            ));
        }
        // A millisecond of slack: epoch times are sums of large and small numbers.
        let inside = |t: f64| a - 1e-6 <= t - t0 && t - t0 < b - 1e-6;
        let i0 = gnss.partition_point(|g| !inside(g.t) && g.t - t0 < a - 1e-6);
        let i1 = i0 + gnss[i0..].iter().take_while(|g| inside(g.t)).count();
        let last = gnss[gnss.len() - 1].t - t0;
        if i1 == i0 && a > last {
            return Err(format!(
                "{name}: starts after the last GNSS epoch ({last:.3} s after the first)"
            ));
        }
        if i1 == i0 {
            return Err(format!("{name}: holds no GNSS epoch"));
        }
        let (Some(before), Some(after)) = (i0.checked_sub(1).map(|i| &gnss[i]), gnss.get(i1))
        else {
            return Err(format!(
                "{name}: needs a GNSS epoch before and after it (the first epoch is t₀ = 0 s, \
                 the last {last:.3} s)"
            ));
        };
        if let Some(prev) = out.last() {
            if before.t < prev.t_b {
                return Err(format!("{name}: overlaps or touches the outage before it"));
            }
        }
        out.push(Outage {
            t_a: before.t,
            t_b: after.t,
            withheld: i1 - i0,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use estimator_core::nalgebra::Vector3;

    #[test]
    fn outage_windows_resolve_to_epochs() {
        let g = |t: f64| GnssEpoch {
            t,
            lla: Vector3::zeros(),
            q: 1,
            ns: 10,
            sd: Vector3::repeat(0.01),
            velocity: Vector3::zeros(),
            sdv: Vector3::repeat(0.05),
        };
        // 4 Hz from t0 = 1000.499 for 120 s.
        let gnss: Vec<GnssEpoch> = (0..480).map(|k| g(1000.499 + 0.25 * k as f64)).collect();
        let o = outages_from_windows(&gnss, &[(40.0, 55.0), (85.0, 100.0)]).unwrap();
        assert_eq!(o.len(), 2);
        assert!((o[0].t_a - 1000.499 - 39.75).abs() < 1e-9, "{o:?}");
        assert!((o[0].t_b - 1000.499 - 55.0).abs() < 1e-9, "{o:?}");
        assert_eq!((o[0].withheld, o[1].withheld), (60, 60));
        // A window between epochs, one past the end, an empty one, overlapping ones.
        assert!(outages_from_windows(&gnss, &[(10.1, 10.2)])
            .unwrap_err()
            .contains("holds no GNSS epoch"));
        assert!(outages_from_windows(&gnss, &[(110.0, 130.0)])
            .unwrap_err()
            .contains("before and after"));
        assert!(outages_from_windows(&gnss, &[(5.0, 5.0)])
            .unwrap_err()
            .contains("after the start"));
        assert!(outages_from_windows(&gnss, &[(10.0, 20.0), (19.0, 30.0)])
            .unwrap_err()
            .contains("overlaps"));
    }
}

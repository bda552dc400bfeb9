//! Comparing a solution with a reference: ENU error statistics, and RTKLIB's `.pos` files.

use nalgebra::Vector3;

use crate::gnss::time::GpsTime;

/// Mean, standard deviation and RMS of a set of ENU errors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnuStats {
    /// Number of errors.
    pub n: usize,
    /// Mean per axis (E, N, U) (m).
    pub mean: Vector3<f64>,
    /// Population standard deviation per axis (ddof = 0) (m).
    pub std: Vector3<f64>,
    /// RMS per axis (m).
    pub rms: Vector3<f64>,
    /// Horizontal RMS √(rms_E² + rms_N²) (m).
    pub horizontal_rms: f64,
    /// 3D RMS (m).
    pub rms_3d: f64,
}

/// The statistics of a set of ENU errors; `None` if empty.
///
/// # Example
///
/// ```
/// use approx::assert_relative_eq;
/// use estimator_core::nalgebra::Vector3;
/// use estimator_models::gnss::positioning::enu_statistics;
///
/// let s = enu_statistics(&[Vector3::new(1.0, 0.0, 2.0), Vector3::new(-1.0, 0.0, 4.0)]).unwrap();
/// assert_relative_eq!(s.mean, Vector3::new(0.0, 0.0, 3.0));
/// assert_relative_eq!(s.std, Vector3::new(1.0, 0.0, 1.0));
/// assert_relative_eq!(s.horizontal_rms, 1.0);
/// ```
pub fn enu_statistics(errors: &[Vector3<f64>]) -> Option<EnuStats> {
    if errors.is_empty() {
        return None;
    }
    let n = errors.len() as f64;
    let mean = errors.iter().sum::<Vector3<f64>>() / n;
    let var = errors
        .iter()
        .map(|e| (e - mean).component_mul(&(e - mean)))
        .sum::<Vector3<f64>>()
        / n;
    let ms = errors
        .iter()
        .map(|e| e.component_mul(e))
        .sum::<Vector3<f64>>()
        / n;
    Some(EnuStats {
        n: errors.len(),
        mean,
        std: var.map(f64::sqrt),
        rms: ms.map(f64::sqrt),
        horizontal_rms: (ms.x + ms.y).sqrt(),
        rms_3d: ms.sum().sqrt(),
    })
}

/// One row of an RTKLIB solution file in ECEF (`out-solformat = xyz`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RtklibRow {
    /// The solution time (GPST), as RTKLIB writes it: the receive time corrected by the
    /// receiver clock, rounded to the millisecond.
    pub time: GpsTime,
    /// ECEF position (m).
    pub position: Vector3<f64>,
    /// Solution quality (5: single).
    pub quality: u8,
    /// Number of satellites used.
    pub satellites: usize,
}

/// Reads the rows of an RTKLIB `.pos` file written with `out-solformat = xyz` (header lines
/// start with `%`). A line that does not parse is an error naming its line number (1-based).
///
/// # Example
///
/// ```
/// use estimator_models::gnss::positioning::read_rtklib_pos;
///
/// let text = "% header\n2005/04/02 00:00:30.000  -3976219.1109   3382373.0059   3652512.9807   5   7\n";
/// let rows = read_rtklib_pos(text).unwrap();
/// assert_eq!(rows[0].time.tow, 518_430.0);
/// assert_eq!(rows[0].satellites, 7);
/// ```
pub fn read_rtklib_pos(text: &str) -> Result<Vec<RtklibRow>, String> {
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('%') {
            continue;
        }
        let bad = |what: &str| format!("line {}: {what}: {line:?}", i + 1);
        let f: Vec<&str> = line.split_whitespace().collect();
        if f.len() < 6 {
            return Err(bad("fewer than 6 columns"));
        }
        let date: Vec<i32> = f[0]
            .split('/')
            .map(|v| v.parse().map_err(|_| bad("bad date")))
            .collect::<Result<_, _>>()?;
        let clock: Vec<f64> = f[1]
            .split(':')
            .map(|v| v.parse().map_err(|_| bad("bad time")))
            .collect::<Result<_, _>>()?;
        if date.len() != 3 || clock.len() != 3 {
            return Err(bad("bad date or time"));
        }
        let (Ok(month), Ok(day), Ok(hour), Ok(minute)) = (
            u32::try_from(date[1]),
            u32::try_from(date[2]),
            u32::try_from(clock[0] as i64),
            u32::try_from(clock[1] as i64),
        ) else {
            return Err(bad("bad date or time"));
        };
        let time = GpsTime::from_calendar(date[0], month, day, hour, minute, clock[2])
            .ok_or_else(|| bad("date out of range"))?;
        let num = |k: usize| f[k].parse::<f64>().map_err(|_| bad("bad number"));
        rows.push(RtklibRow {
            time,
            position: Vector3::new(num(2)?, num(3)?, num(4)?),
            quality: f[5].parse().map_err(|_| bad("bad quality"))?,
            satellites: f.get(6).and_then(|v| v.parse().ok()).unwrap_or(0),
        });
    }
    Ok(rows)
}

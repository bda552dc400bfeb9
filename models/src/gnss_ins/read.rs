//! The readers of the two logs, `imu.csv` and the RTKLIB `.pos` solution, whose errors name
//! the file, the line and the column.

use std::fmt;

use estimator_core::nalgebra::{Matrix3, Vector3};

/// A malformed line of a data file: which file, line (1-based) and column (1-based field
/// number), and what is wrong.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReadError {
    /// The file's name (or path) as given to the reader.
    pub file: String,
    /// Line number, from 1.
    pub line: usize,
    /// Column: the 1-based number of the offending field (0 for the line as a whole).
    pub column: usize,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for ReadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}:{}:{}: {}",
            self.file, self.line, self.column, self.message
        )
    }
}

impl std::error::Error for ReadError {}

fn read_error(file: &str, line: usize, column: usize, message: impl Into<String>) -> ReadError {
    ReadError {
        file: file.to_string(),
        line,
        column,
        message: message.into(),
    }
}

fn parse_field(file: &str, line: usize, column: usize, field: &str) -> Result<f64, ReadError> {
    let v: f64 = field
        .parse()
        .map_err(|e| read_error(file, line, column, format!("{field:?}: {e}")))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(read_error(
            file,
            line,
            column,
            format!("{field:?} is not finite"),
        ))
    }
}

/// One IMU sample, in the IMU's own axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuSample {
    /// `t_gps_s`: GPS time in continuous seconds since 1980-01-06 (without the time offset).
    pub t: f64,
    /// Specific force (m/s²), IMU axes.
    pub f: Vector3<f64>,
    /// Angular rate (rad/s), IMU axes.
    pub w: Vector3<f64>,
}

/// The header `imu.csv` must start with.
pub const IMU_HEADER: &str = "t_gps_s,acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z";

/// Parses `imu.csv` (the README's format: the header [`IMU_HEADER`], then 7 comma-separated
/// numbers per line, times strictly increasing). `file` names the file in errors.
pub fn parse_imu(text: &str, file: &str) -> Result<Vec<ImuSample>, ReadError> {
    let mut lines = text.lines().enumerate();
    match lines.next() {
        Some((_, h)) if h.trim() == IMU_HEADER => {}
        Some((_, h)) => {
            return Err(read_error(
                file,
                1,
                0,
                format!("expected the header {IMU_HEADER:?}, found {h:?}"),
            ))
        }
        None => return Err(read_error(file, 1, 0, "empty file")),
    }
    let mut out: Vec<ImuSample> = Vec::new();
    for (i, line) in lines {
        let n = i + 1;
        if line.trim().is_empty() {
            continue;
        }
        let mut v = [0.0; 7];
        let mut count = 0;
        for (j, field) in line.split(',').enumerate() {
            if j >= 7 {
                return Err(read_error(file, n, j + 1, "more than 7 fields"));
            }
            v[j] = parse_field(file, n, j + 1, field.trim())?;
            count = j + 1;
        }
        if count != 7 {
            return Err(read_error(
                file,
                n,
                count + 1,
                format!("{count} fields, expected 7"),
            ));
        }
        if let Some(last) = out.last() {
            if v[0] <= last.t {
                return Err(read_error(
                    file,
                    n,
                    1,
                    format!("time {} not after the previous {}", v[0], last.t),
                ));
            }
        }
        out.push(ImuSample {
            t: v[0],
            f: Vector3::new(v[1], v[2], v[3]),
            w: Vector3::new(v[4], v[5], v[6]),
        });
    }
    Ok(out)
}

/// One epoch of the GNSS solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GnssEpoch {
    /// GPS time in continuous seconds since 1980-01-06 (the scale of `imu.csv`).
    pub t: f64,
    /// Latitude, longitude (rad), ellipsoidal height (m).
    pub lla: Vector3<f64>,
    /// Solution quality: 1 fix, 2 float, 5 single.
    pub q: u8,
    /// Number of satellites.
    pub ns: u32,
    /// Position σ north, east, up (m).
    pub sd: Vector3<f64>,
    /// Velocity in NED (m/s; the file's up velocity negated).
    pub velocity: Vector3<f64>,
    /// Velocity σ north, east, up (m/s).
    pub sdv: Vector3<f64>,
}

impl GnssEpoch {
    /// The README's (upstream's) σ factor for the solution quality: 1 fix, 2 float, 5 other.
    pub fn quality_factor(&self) -> f64 {
        match self.q {
            1 => 1.0,
            2 => 2.0,
            _ => 5.0,
        }
    }

    /// The position covariance R in NED (m²): the sd columns times the quality factor.
    pub fn position_covariance(&self) -> Matrix3<f64> {
        let s = self.sd * self.quality_factor();
        Matrix3::from_diagonal(&s.component_mul(&s))
    }

    /// The velocity covariance R in NED ((m/s)²): the sd columns times the quality factor.
    pub fn velocity_covariance(&self) -> Matrix3<f64> {
        let s = self.sdv * self.quality_factor();
        Matrix3::from_diagonal(&s.component_mul(&s))
    }
}

/// Days from 1980-01-06 to the civil date (proleptic Gregorian).
pub(super) fn days_since_gps_epoch(y: i64, m: i64, d: i64) -> i64 {
    // Days from 1970-01-01 (Howard Hinnant's days_from_civil).
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = (m + 9) % 12;
    let doy = (153 * mp + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146097 + doe - 719468 - 3657
}

fn parse_date_time(file: &str, n: usize, date: &str, time: &str) -> Result<f64, ReadError> {
    let ymd: Vec<&str> = date.split('/').collect();
    let hms: Vec<&str> = time.split(':').collect();
    if ymd.len() != 3 {
        return Err(read_error(file, n, 1, format!("date {date:?} not y/m/d")));
    }
    if hms.len() != 3 {
        return Err(read_error(file, n, 2, format!("time {time:?} not h:m:s")));
    }
    let int = |s: &str, col: usize, lo: i64, hi: i64| -> Result<i64, ReadError> {
        let v: i64 = s
            .parse()
            .map_err(|e| read_error(file, n, col, format!("{s:?}: {e}")))?;
        if (lo..=hi).contains(&v) {
            Ok(v)
        } else {
            Err(read_error(file, n, col, format!("{v} outside {lo}..={hi}")))
        }
    };
    let (y, m, d) = (
        int(ymd[0], 1, 1980, 9999)?,
        int(ymd[1], 1, 1, 12)?,
        int(ymd[2], 1, 1, 31)?,
    );
    let (hh, mm) = (int(hms[0], 2, 0, 23)?, int(hms[1], 2, 0, 59)?);
    let ss = parse_field(file, n, 2, hms[2])?;
    if !(0.0..61.0).contains(&ss) {
        return Err(read_error(
            file,
            n,
            2,
            format!("seconds {ss} outside [0, 61)"),
        ));
    }
    Ok(days_since_gps_epoch(y, m, d) as f64 * 86400.0 + (hh * 3600 + mm * 60) as f64 + ss)
}

/// Parses an RTKLIB `.pos` solution with the README's 24 columns (`%` lines are comments).
/// Times are converted to continuous GPS seconds, t = days since 1980-01-06 · 86400 + seconds
/// of day; the velocity to NED. `file` names the file in errors.
pub fn parse_pos(text: &str, file: &str) -> Result<Vec<GnssEpoch>, ReadError> {
    let mut out: Vec<GnssEpoch> = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let n = i + 1;
        let line = line.trim();
        if line.is_empty() || line.starts_with('%') {
            continue;
        }
        let fields: Vec<&str> = line.split_whitespace().collect();
        let t = parse_date_time(file, n, fields[0], fields.get(1).copied().unwrap_or(""))?;
        let mut v = [0.0; 24];
        for (j, field) in fields.iter().enumerate().skip(2) {
            if j >= 24 {
                return Err(read_error(file, n, j + 1, "more than 24 columns"));
            }
            v[j] = parse_field(file, n, j + 1, field)?;
        }
        if fields.len() != 24 {
            return Err(read_error(
                file,
                n,
                fields.len() + 1,
                format!("{} columns, expected 24", fields.len()),
            ));
        }
        if !(-90.0..=90.0).contains(&v[2]) {
            return Err(read_error(file, n, 3, format!("latitude {}", v[2])));
        }
        let q = v[5];
        if q.fract() != 0.0 || !(1.0..=6.0).contains(&q) {
            return Err(read_error(file, n, 6, format!("quality {q} not 1..=6")));
        }
        if let Some(last) = out.last() {
            if t <= last.t {
                return Err(read_error(file, n, 2, "time not after the previous epoch"));
            }
        }
        out.push(GnssEpoch {
            t,
            lla: Vector3::new(v[2].to_radians(), v[3].to_radians(), v[4]),
            q: q as u8,
            ns: v[6].max(0.0) as u32,
            sd: Vector3::new(v[7], v[8], v[9]),
            velocity: Vector3::new(v[15], v[16], -v[17]),
            sdv: Vector3::new(v[18], v[19], v[20]),
        });
    }
    Ok(out)
}

/// Reads and parses `imu.csv` at `path`.
pub fn read_imu(path: &str) -> Result<Vec<ImuSample>, ReadError> {
    let text = std::fs::read_to_string(path).map_err(|e| read_error(path, 0, 0, e.to_string()))?;
    parse_imu(&text, path)
}

/// Reads and parses `gnss.pos` at `path`.
pub fn read_pos(path: &str) -> Result<Vec<GnssEpoch>, ReadError> {
    let text = std::fs::read_to_string(path).map_err(|e| read_error(path, 0, 0, e.to_string()))?;
    parse_pos(&text, path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn gps_time_of_the_first_epoch() {
        // README: the first GNSS epoch 2025-07-08 19:34:18.499 is t_gps_s 1436038458.499, and
        // week 2374, TOW 243261.854 s is t 1436038461.854.
        let t = parse_date_time("x", 1, "2025/07/08", "19:34:18.499").unwrap();
        assert_relative_eq!(t, 1436038458.499, epsilon = 1e-6);
        assert_relative_eq!(2374.0 * 604800.0 + 243261.854, 1436038461.854);
        assert_eq!(days_since_gps_epoch(1980, 1, 6), 0);
    }

    #[test]
    fn readers_name_file_line_and_column() {
        let h = IMU_HEADER;
        let e = parse_imu(&format!("{h}\n1,2,3,4,5,6,7\n2,2,3,x,5,6,7\n"), "imu.csv").unwrap_err();
        assert_eq!((e.file.as_str(), e.line, e.column), ("imu.csv", 3, 4));
        assert!(e.to_string().starts_with("imu.csv:3:4: "), "{e}");
        let e = parse_imu(&format!("{h}\n1,2,3,4,5,6\n"), "imu.csv").unwrap_err();
        assert_eq!((e.line, e.column), (2, 7));
        let e = parse_imu(&format!("{h}\n1,2,3,4,5,6,7\n1,2,3,4,5,6,7\n"), "f").unwrap_err();
        assert_eq!((e.line, e.column), (3, 1));
        let e = parse_imu("t,a\n", "f").unwrap_err();
        assert_eq!((e.line, e.column), (1, 0));
        let e = parse_imu(&format!("{h}\n1,2,3,4,5,6,inf\n"), "f").unwrap_err();
        assert_eq!((e.line, e.column), (2, 7));
        let e = parse_pos("% c\n2025/07/08 19:34:18.499 40 -105 1601 1\n", "p").unwrap_err();
        assert_eq!((e.line, e.column), (2, 7));
        let e = parse_pos("2025/13/08 19:34:18.499\n", "p").unwrap_err();
        assert_eq!((e.line, e.column), (1, 1));
        let e = parse_pos("2025/07/08\n", "p").unwrap_err();
        assert_eq!((e.line, e.column), (1, 2));
    }
}

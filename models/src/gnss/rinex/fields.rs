//! Low-level field access: the lines of a file, fixed-column fields, satellite identifiers,
//! calendar dates, the `RINEX VERSION / TYPE` line and a file's bytes.

use std::path::Path;

use super::types::{parse_sat, RinexError, SatId};
use crate::gnss::time::GpsTime;

pub(super) type Result<T> = std::result::Result<T, RinexError>;

/// The text of a file, split into lines, with the file name for errors.
pub(super) struct Source<'a> {
    pub(super) file: &'a str,
    pub(super) lines: Vec<&'a str>,
}

impl<'a> Source<'a> {
    pub(super) fn new(text: &'a str, file: &'a str) -> Source<'a> {
        Source {
            file,
            lines: text.lines().collect(),
        }
    }

    /// An error at 0-based line index `i` and 0-based column `col`.
    pub(super) fn err(
        &self,
        i: usize,
        col: Option<usize>,
        message: impl Into<String>,
    ) -> RinexError {
        RinexError {
            file: self.file.to_string(),
            line: i + 1,
            column: col.map(|c| c + 1),
            message: message.into(),
        }
    }

    /// Line `i`, or a truncation error naming `what` was being read (reported on the last line).
    pub(super) fn line(&self, i: usize, what: &str) -> Result<&'a str> {
        self.lines.get(i).copied().ok_or_else(|| {
            self.err(
                self.lines.len().saturating_sub(1),
                None,
                format!("file ends inside {what} (truncated?)"),
            )
        })
    }
}

/// Bytes `start..end` of `line` (0-based, clamped to the line, moved to char boundaries).
pub(super) fn col(line: &str, start: usize, end: usize) -> &str {
    let mut end = end.min(line.len());
    let mut start = start.min(end);
    while !line.is_char_boundary(start) {
        start -= 1;
    }
    while !line.is_char_boundary(end) {
        end -= 1;
    }
    line.get(start..end).unwrap_or("")
}

/// The header label of a line (columns 61–80), trimmed.
pub(super) fn label(line: &str) -> &str {
    col(line, 60, 80).trim()
}

/// A floating-point field at bytes `start..start+len`; blank gives `None`. Fortran `D`
/// exponents are accepted; non-finite values are refused.
pub(super) fn float(
    src: &Source,
    i: usize,
    line: &str,
    start: usize,
    len: usize,
    what: &str,
) -> Result<Option<f64>> {
    let text = col(line, start, start + len).trim();
    if text.is_empty() {
        return Ok(None);
    }
    let value: f64 = text
        .replace(['D', 'd'], "E")
        .parse()
        .map_err(|_| src.err(i, Some(start), format!("{what}: {text:?} is not a number")))?;
    if !value.is_finite() {
        return Err(src.err(i, Some(start), format!("{what}: {text:?} is not finite")));
    }
    Ok(Some(value))
}

/// An integer field at bytes `start..start+len`; blank gives `None`.
pub(super) fn int(
    src: &Source,
    i: usize,
    line: &str,
    start: usize,
    len: usize,
    what: &str,
) -> Result<Option<i64>> {
    let text = col(line, start, start + len).trim();
    if text.is_empty() {
        return Ok(None);
    }
    text.parse().map(Some).map_err(|_| {
        src.err(
            i,
            Some(start),
            format!("{what}: {text:?} is not an integer"),
        )
    })
}

/// A required integer field in `lo..=hi`.
#[allow(clippy::too_many_arguments)]
pub(super) fn int_in(
    src: &Source,
    i: usize,
    line: &str,
    start: usize,
    len: usize,
    what: &str,
    lo: i64,
    hi: i64,
) -> Result<i64> {
    match int(src, i, line, start, len, what)? {
        None => Err(src.err(i, Some(start), format!("{what} is missing"))),
        Some(v) if v < lo || v > hi => {
            Err(src.err(i, Some(start), format!("{what} {v} is outside {lo}..={hi}")))
        }
        Some(v) => Ok(v),
    }
}

/// A required floating-point field.
pub(super) fn float_req(
    src: &Source,
    i: usize,
    line: &str,
    start: usize,
    len: usize,
    what: &str,
) -> Result<f64> {
    float(src, i, line, start, len, what)?
        .ok_or_else(|| src.err(i, Some(start), format!("{what} is missing")))
}

/// A satellite identifier at bytes `start..start+3` of line `i`.
pub(super) fn sat_at(src: &Source, i: usize, line: &str, start: usize) -> Result<SatId> {
    let text = col(line, start, start + 3);
    if text.len() < 3 && text.trim().is_empty() {
        return Err(src.err(i, Some(start), "satellite identifier is missing"));
    }
    parse_sat(text).map_err(|m| src.err(i, Some(start), format!("{m} in {text:?}")))
}

/// A 2-digit RINEX 2 year: 80–99 → 1980–1999, 00–79 → 2000–2079.
pub(super) fn full_year(yy: i64) -> i64 {
    if yy < 80 {
        2000 + yy
    } else if yy < 100 {
        1900 + yy
    } else {
        yy
    }
}

/// Where a record writes its time: the year at byte `year` (two digits in RINEX 2, else four)
/// over `year_width` bytes, then month, day, hour and minute as I3 each, then the second over
/// `second_width` bytes (an I3 integer where `integer_second`); a date that is no GPS time is
/// an error at byte `column`.
#[derive(Debug, Clone, Copy)]
pub(super) struct TimeFields {
    pub(super) year: usize,
    pub(super) year_width: usize,
    pub(super) two_digit_year: bool,
    pub(super) second_width: usize,
    pub(super) integer_second: bool,
    pub(super) column: usize,
}

impl TimeFields {
    /// A four-digit year at `year` over `year_width` bytes, the second over `second_width`
    /// bytes (an I3 integer where `integer_second`), errors at byte `column`.
    pub(super) const fn four_digit(
        year: usize,
        year_width: usize,
        second_width: usize,
        integer_second: bool,
        column: usize,
    ) -> TimeFields {
        TimeFields {
            year,
            year_width,
            two_digit_year: false,
            second_width,
            integer_second,
            column,
        }
    }

    /// RINEX 2's two-digit year (I3 at byte `year`), the second a float of `second_width`
    /// bytes, errors at byte `column`.
    pub(super) const fn two_digit(year: usize, second_width: usize, column: usize) -> TimeFields {
        TimeFields {
            year,
            year_width: 3,
            two_digit_year: true,
            second_width,
            integer_second: false,
            column,
        }
    }
}

/// The GPS time written on line `i` as `f` says, each field checked for its range.
pub(super) fn time_fields(src: &Source, i: usize, line: &str, f: TimeFields) -> Result<GpsTime> {
    let year = if f.two_digit_year {
        full_year(int_in(src, i, line, f.year, f.year_width, "year", 0, 99)?)
    } else {
        int_in(src, i, line, f.year, f.year_width, "year", 1980, 9999)?
    };
    let at = |k: usize| f.year + f.year_width + 3 * k;
    let month = int_in(src, i, line, at(0), 3, "month", 1, 12)?;
    let day = int_in(src, i, line, at(1), 3, "day", 1, 31)?;
    let hour = int_in(src, i, line, at(2), 3, "hour", 0, 23)?;
    let minute = int_in(src, i, line, at(3), 3, "minute", 0, 59)?;
    let second = if f.integer_second {
        int_in(src, i, line, at(4), f.second_width, "second", 0, 60)? as f64
    } else {
        float_req(src, i, line, at(4), f.second_width, "second")?
    };
    let t = match (
        i32::try_from(year),
        u32::try_from(month),
        u32::try_from(day),
        u32::try_from(hour),
        u32::try_from(minute),
    ) {
        (Ok(y), Ok(mo), Ok(d), Ok(h), Ok(mi)) => GpsTime::from_calendar(y, mo, d, h, mi, second),
        _ => None,
    };
    t.ok_or_else(|| {
        src.err(
            i,
            Some(f.column),
            format!(
                "{year:04}-{month:02}-{day:02} {hour:02}:{minute:02}:{second} is not a valid GPS date and time"
            ),
        )
    })
}

/// Version and type letters from the `RINEX VERSION / TYPE` line.
pub(super) struct VersionLine {
    pub(super) version: f64,
    pub(super) major: u32,
    pub(super) file_type: char,
    pub(super) system: char,
}

pub(super) fn version_line(src: &Source) -> Result<VersionLine> {
    let first = src
        .lines
        .first()
        .copied()
        .ok_or_else(|| src.err(0, None, "empty file"))?;
    if label(first) != "RINEX VERSION / TYPE" {
        return Err(src.err(
            0,
            Some(60),
            "not a RINEX file: the first line is not RINEX VERSION / TYPE",
        ));
    }
    let version = float_req(src, 0, first, 0, 9, "format version")?;
    let major = version.floor();
    let file_type = col(first, 20, 21).chars().next().unwrap_or(' ');
    let system = col(first, 40, 41).chars().next().unwrap_or(' ');
    if !(2.0..5.0).contains(&major) {
        return Err(src.err(
            0,
            Some(0),
            format!("unsupported RINEX version {version} (2.xx, 3.xx and 4.xx are read)"),
        ));
    }
    Ok(VersionLine {
        version,
        major: major as u32,
        file_type,
        system,
    })
}

/// Reads a file's bytes and its display name.
pub(super) fn read_bytes(path: &Path) -> std::result::Result<(Vec<u8>, String), RinexError> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| RinexError {
        file: name.clone(),
        line: 0,
        column: None,
        message: format!("cannot read the file: {e}"),
    })?;
    Ok((bytes, name))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_clamp_and_respect_char_boundaries() {
        assert_eq!(col("abcdef", 2, 4), "cd");
        assert_eq!(col("abc", 2, 10), "c");
        assert_eq!(col("abc", 5, 10), "");
        // 'é' is two bytes (1..3): a cut inside it moves back to a boundary.
        assert_eq!(col("aébc", 2, 4), "éb");
        assert_eq!(col("aébc", 0, 2), "a");
    }

    #[test]
    fn fortran_exponents_and_blank_fields() {
        let src = Source::new("x", "t");
        let line = "   -2.676621079440D-06 5.957618006510d-03   .5E+01                   ";
        assert_eq!(
            float(&src, 0, line, 3, 19, "a").unwrap(),
            Some(-2.676621079440e-06)
        );
        assert_eq!(
            float(&src, 0, line, 22, 19, "b").unwrap(),
            Some(5.957618006510e-03)
        );
        assert_eq!(float(&src, 0, line, 41, 10, "c").unwrap(), Some(5.0));
        assert_eq!(float(&src, 0, line, 51, 19, "d").unwrap(), None);
        let e = float(&src, 0, "  1.0.0", 0, 7, "e").unwrap_err();
        assert_eq!((e.line, e.column), (1, Some(1)));
        assert!(float(&src, 0, "inf", 0, 3, "f").is_err());
        assert_eq!(full_year(79), 2079);
        assert_eq!(full_year(80), 1980);
    }
}

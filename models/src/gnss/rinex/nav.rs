//! Navigation files: the header's ionosphere and leap seconds, RINEX 2 and 3 records, RINEX 4
//! `EPH` and `ION` records, and each GPS record checked as a [`GpsEphemeris`].

use std::path::Path;

use super::fields::{
    col, float, float_req, int, int_in, label, read_bytes, sat_at, time_fields, version_line,
    Result, Source, TimeFields,
};
use super::types::{NavFile, NavHeader, RinexError, SatId, System};
use crate::gnss::compressed;
use crate::gnss::ephemeris::GpsEphemeris;
use crate::gnss::time::{GpsTime, SECONDS_PER_WEEK};

/// The time of a RINEX 3/4 navigation record or message: `yyyy mm dd hh mm ss` (4X, I4 or a
/// 5-byte field after the satellite, then 5(1X, I2.2)).
const V3_RECORD_TIME: TimeFields = TimeFields::four_digit(4, 4, 3, true, 4);

/// Parses a RINEX 2.xx GPS or 3.xx navigation file from its text; `file` names it in errors.
///
/// GPS records become [`GpsEphemeris`] values; RINEX 3 records of other systems are skipped
/// by their length. Each record is checked: every orbit field present and numeric, the
/// date valid, `0 ≤ e < 1`, `√A > 0`, the week an integer. `toe` gets the record's GPS week
/// and is then placed within half a week of `toc` (a record written at a week boundary
/// can carry the other week).
pub fn parse_nav(text: &str, file: &str) -> std::result::Result<NavFile, RinexError> {
    parse_nav_bytes(text.as_bytes(), file)
}

/// Parses a navigation file from its bytes as they are on disk: plain, gzip or Unix
/// compress, in any nesting ([`compressed::decode`]); `file` names it in errors.
pub fn parse_nav_bytes(bytes: &[u8], file: &str) -> std::result::Result<NavFile, RinexError> {
    let decoded = compressed::decode(bytes, file)?;
    parse_nav_text(&decoded.text, file).map_err(|e| decoded.locate(e))
}

fn parse_nav_text(text: &str, file: &str) -> std::result::Result<NavFile, RinexError> {
    let src = Source::new(text, file);
    let v = version_line(&src)?;
    let gps_file = match (v.major, v.file_type) {
        (2, 'N') => true,
        (3, 'N') | (4, 'N') => false,
        (2, 'G') | (2, 'H') => {
            return Err(src.err(
                0,
                Some(20),
                format!(
                    "RINEX 2 {} navigation file: only GPS navigation files are read",
                    if v.file_type == 'G' {
                        "GLONASS"
                    } else {
                        "SBAS"
                    }
                ),
            ))
        }
        (_, t) => {
            return Err(src.err(
                0,
                Some(20),
                format!("not a navigation file (file type {t:?})"),
            ))
        }
    };
    let mut header = NavHeader {
        version: v.version,
        iono_alpha: None,
        iono_beta: None,
        leap_seconds: None,
    };
    let mut i = 1;
    loop {
        let line = src.line(i, "the header (no END OF HEADER)")?;
        match label(line) {
            "END OF HEADER" => break,
            "ION ALPHA" => header.iono_alpha = Some(four(&src, i, line, 2, "ION ALPHA")?),
            "ION BETA" => header.iono_beta = Some(four(&src, i, line, 2, "ION BETA")?),
            "IONOSPHERIC CORR" => match col(line, 0, 4) {
                "GPSA" => header.iono_alpha = Some(four(&src, i, line, 5, "GPSA")?),
                "GPSB" => header.iono_beta = Some(four(&src, i, line, 5, "GPSB")?),
                _ => {}
            },
            "LEAP SECONDS" => {
                header.leap_seconds = int(&src, i, line, 0, 6, "leap seconds")?
                    .map(|l| {
                        i32::try_from(l)
                            .map_err(|_| src.err(i, Some(0), "leap seconds out of range"))
                    })
                    .transpose()?;
            }
            _ => {}
        }
        i += 1;
    }

    let mut ephemerides = Vec::new();
    if v.major == 4 {
        nav_records_v4(&src, i + 1, &mut header, &mut ephemerides)?;
        return Ok(NavFile {
            header,
            ephemerides,
        });
    }
    let mut i = i + 1;
    while i < src.lines.len() {
        let line = src.lines[i];
        if line.trim().is_empty() {
            i += 1;
            continue;
        }
        let system = if gps_file {
            System::Gps
        } else {
            let c = line.chars().next().unwrap_or(' ');
            System::from_letter(c).ok_or_else(|| {
                src.err(
                    i,
                    Some(0),
                    format!(
                        "expected a navigation record starting with a system letter, found {c:?}"
                    ),
                )
            })?
        };
        let record_lines = match system {
            System::Glonass | System::Sbas => 4,
            _ => 8,
        };
        let what = format!("the navigation record at line {}", i + 1);
        let mut record = Vec::with_capacity(record_lines);
        record.push(line);
        for k in 1..record_lines {
            let next = src.line(i + k, &what)?;
            if !next.starts_with(' ') {
                return Err(src.err(
                    i + k,
                    Some(0),
                    format!(
                        "{what} ({} record of {record_lines} lines) has only {k}",
                        system.letter()
                    ),
                ));
            }
            record.push(next);
        }
        if system == System::Gps {
            ephemerides.push(gps_record(&src, i, &record, gps_file)?);
        }
        i += record_lines;
    }
    Ok(NavFile {
        header,
        ephemerides,
    })
}

/// Reads and parses a navigation file (see [`parse_nav`]).
///
/// # Example
///
/// ```
/// use estimator_models::gnss::rinex::read_nav;
/// use std::path::Path;
///
/// let path = Path::new(env!("CARGO_MANIFEST_DIR"))
///     .join("../tests/data/gnss/rtklib-0759/07590920.05n");
/// let nav = read_nav(&path).unwrap();
/// assert_eq!(nav.header.iono_alpha, Some([1.1180e-08, 1.4900e-08, -5.9600e-08, -5.9600e-08]));
/// assert_eq!(nav.header.iono_beta, Some([8.8060e+04, 1.6380e+04, -1.9660e+05, -1.3110e+05]));
/// let first = &nav.ephemerides[0];
/// assert_eq!(first.sat.to_string(), "G01");
/// approx::assert_relative_eq!(first.sqrt_a, 5.153636478420e+03);
/// ```
pub fn read_nav(path: &Path) -> std::result::Result<NavFile, RinexError> {
    let (bytes, name) = read_bytes(path)?;
    parse_nav_bytes(&bytes, &name)
}

/// The records of a RINEX 4 navigation file from line index `i` on: each starts with a
/// `> TYPE SAT MSG` line and runs to the next `>` line. GPS `LNAV` ephemerides (8 lines, as in
/// RINEX 3) become [`GpsEphemeris`] values; the first GPS `LNAV` ionosphere record (Klobuchar
/// α and β, 3 lines) fills the header's `iono_alpha` and `iono_beta` when the header has none;
/// every other `EPH`, `STO`, `EOP` and `ION` record is skipped.
fn nav_records_v4(
    src: &Source,
    mut i: usize,
    header: &mut NavHeader,
    ephemerides: &mut Vec<GpsEphemeris>,
) -> Result<()> {
    while i < src.lines.len() {
        let line = src.lines[i];
        if line.trim().is_empty() {
            i += 1;
            continue;
        }
        if !line.starts_with("> ") {
            return Err(src.err(
                i,
                Some(0),
                "expected a RINEX 4 record line '> TYPE SAT MSG' (e.g. '> EPH G01 LNAV')",
            ));
        }
        let kind = col(line, 2, 5);
        let sat_text = col(line, 6, 9);
        let message = col(line, 10, 14).trim();
        if !matches!(kind, "EPH" | "STO" | "EOP" | "ION") {
            return Err(src.err(
                i,
                Some(2),
                format!("unknown record type {kind:?} (EPH, STO, EOP and ION are defined)"),
            ));
        }
        let sat = sat_at(src, i, line, 6)?;
        let end = (i + 1..src.lines.len())
            .find(|&k| src.lines[k].starts_with('>'))
            .unwrap_or(src.lines.len());
        let record: Vec<&str> = src.lines[i + 1..end].to_vec();
        let expect = |n: usize| -> Result<()> {
            if record.len() == n {
                Ok(())
            } else {
                Err(src.err(
                    i,
                    Some(0),
                    format!(
                        "the {kind} {sat_text} {message} record has {} lines after this one, {n} expected",
                        record.len()
                    ),
                ))
            }
        };
        match (kind, sat.system, message) {
            ("EPH", System::Gps, "LNAV") => {
                expect(8)?;
                if col(record[0], 0, 3) != sat_text {
                    return Err(src.err(
                        i + 1,
                        Some(0),
                        format!(
                            "the record line names {sat_text} but its data line {:?}",
                            col(record[0], 0, 3)
                        ),
                    ));
                }
                ephemerides.push(gps_record(src, i + 1, &record, false)?);
            }
            ("ION", System::Gps, "LNAV") => {
                expect(3)?;
                let (a, b) = (i + 1, i + 2);
                // The transmission time (4X, I4, 5(1X, I2.2)) is checked, not kept.
                time_fields(src, a, record[0], V3_RECORD_TIME)?;
                let at = |k: usize| 4 + 19 * k;
                let mut alpha = [0.0; 4];
                let mut beta = [0.0; 4];
                for (k, slot) in alpha.iter_mut().take(3).enumerate() {
                    *slot = float_req(src, a, record[0], 23 + 19 * k, 19, "Klobuchar alpha")?;
                }
                alpha[3] = float_req(src, b, record[1], at(0), 19, "Klobuchar alpha3")?;
                for (k, slot) in beta.iter_mut().take(3).enumerate() {
                    *slot = float_req(src, b, record[1], at(k + 1), 19, "Klobuchar beta")?;
                }
                beta[3] = float_req(src, i + 3, record[2], at(0), 19, "Klobuchar beta3")?;
                if header.iono_alpha.is_none() && header.iono_beta.is_none() {
                    header.iono_alpha = Some(alpha);
                    header.iono_beta = Some(beta);
                }
            }
            _ => {}
        }
        i = end;
    }
    Ok(())
}

/// Four D12.4 values from byte `start` on (ionosphere header records).
fn four(src: &Source, i: usize, line: &str, start: usize, what: &str) -> Result<[f64; 4]> {
    let mut out = [0.0; 4];
    for (k, slot) in out.iter_mut().enumerate() {
        *slot = float_req(src, i, line, start + 12 * k, 12, what)?;
    }
    Ok(out)
}

/// One GPS navigation record (8 lines from line index `i`).
fn gps_record(src: &Source, i: usize, record: &[&str], v2: bool) -> Result<GpsEphemeris> {
    let first = record[0];
    let (sat, toc, values_at) = if v2 {
        let prn = int_in(src, i, first, 0, 2, "satellite number", 1, 99)? as u8;
        let toc = time_fields(src, i, first, TimeFields::two_digit(2, 5, 3))?;
        let sat = SatId {
            system: System::Gps,
            prn,
        };
        (sat, toc, 3)
    } else {
        let sat = sat_at(src, i, first, 0)?;
        let toc = time_fields(src, i, first, TimeFields::four_digit(3, 5, 3, true, 4))?;
        (sat, toc, 4)
    };
    // Field (line, slot) of the record: line 0 holds af0..af2 in slots 1..3.
    let field = |l: usize, slot: usize, what: &str, required: bool| -> Result<f64> {
        let start = values_at + 19 * slot;
        let value = float(src, i + l, record[l], start, 19, what)?;
        match value {
            Some(v) => Ok(v),
            None if required => Err(src.err(i + l, Some(start), format!("{what} is missing"))),
            None => Ok(0.0),
        }
    };
    let af0 = field(0, 1, "af0", true)?;
    let af1 = field(0, 2, "af1", true)?;
    let af2 = field(0, 3, "af2", true)?;
    let iode = field(1, 0, "IODE", true)?;
    let crs = field(1, 1, "Crs", true)?;
    let delta_n = field(1, 2, "Delta n", true)?;
    let m0 = field(1, 3, "M0", true)?;
    let cuc = field(2, 0, "Cuc", true)?;
    let e = field(2, 1, "e", true)?;
    let cus = field(2, 2, "Cus", true)?;
    let sqrt_a = field(2, 3, "sqrt(A)", true)?;
    let toe_sow = field(3, 0, "Toe", true)?;
    let cic = field(3, 1, "Cic", true)?;
    let omega0 = field(3, 2, "OMEGA0", true)?;
    let cis = field(3, 3, "Cis", true)?;
    let i0 = field(4, 0, "i0", true)?;
    let crc = field(4, 1, "Crc", true)?;
    let omega = field(4, 2, "omega", true)?;
    let omega_dot = field(4, 3, "OMEGA DOT", true)?;
    let idot = field(5, 0, "IDOT", true)?;
    let week = field(5, 2, "GPS week", true)?;
    let sv_accuracy = field(6, 0, "SV accuracy", false)?;
    let health = field(6, 1, "SV health", true)?;
    let tgd = field(6, 2, "TGD", true)?;
    let iodc = field(6, 3, "IODC", false)?;

    let column = |slot: usize| Some(values_at + 19 * slot);
    if !(0.0..1.0).contains(&e) {
        return Err(src.err(
            i + 2,
            column(1),
            format!("eccentricity {e} is outside [0, 1)"),
        ));
    }
    if sqrt_a <= 0.0 {
        return Err(src.err(
            i + 2,
            column(3),
            format!("sqrt(A) {sqrt_a} is not positive"),
        ));
    }
    if !(0.0..=SECONDS_PER_WEEK).contains(&toe_sow) {
        return Err(src.err(
            i + 3,
            column(0),
            format!("Toe {toe_sow} s is outside the week"),
        ));
    }
    if week.fract() != 0.0 || !(0.0..=f64::from(u32::MAX)).contains(&week) {
        return Err(src.err(
            i + 5,
            column(2),
            format!("GPS week {week} is not a week number"),
        ));
    }
    let mut toe = GpsTime {
        week: week as u32,
        tow: toe_sow,
    };
    let half_week = SECONDS_PER_WEEK / 2.0;
    if toe.diff(&toc) > half_week && toe.week > 0 {
        toe.week -= 1;
    } else if toe.diff(&toc) < -half_week {
        toe.week = toe.week.saturating_add(1);
    }
    Ok(GpsEphemeris {
        sat,
        toc,
        toe,
        af0,
        af1,
        af2,
        iode,
        iodc,
        crs,
        crc,
        cus,
        cuc,
        cis,
        cic,
        delta_n,
        m0,
        e,
        sqrt_a,
        omega0,
        i0,
        omega,
        omega_dot,
        idot,
        tgd,
        health,
        sv_accuracy,
    })
}

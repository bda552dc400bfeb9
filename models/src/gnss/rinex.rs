//! RINEX 2.x, 3.x and 4.x observation and GPS navigation files, plain or compressed, with errors
//! that name the file, line and column.
//!
//! # What is read
//!
//! - **Observation files**, RINEX 2.xx (2.10/2.11) and 3.xx (3.00–3.05): the header fields of
//!   [`ObsHeader`] and every observation epoch. RINEX 2: more than 12 satellites per epoch
//!   (continuation lines of the satellite list), more than 5 observation types (several data
//!   lines per satellite) and more than 9 in the header (`# / TYPES OF OBSERV` continuation),
//!   2-digit years (80–99 → 19xx, 00–79 → 20xx). RINEX 3: `>` epoch lines and per-system
//!   observation types (`SYS / # / OBS TYPES`, with continuation lines). RINEX 4.xx
//!   observation files, whose records are those of 3.05, are read as 3.xx.
//! - **Epoch flags**: 0 (OK) and 1 (power failure since the previous epoch) are observation
//!   epochs and are kept, with their flag. 2–5 (antenna moving, new site, header information,
//!   external event) are followed by as many header records as the satellite-count field
//!   says; those are read as header lines (a new `# / TYPES OF OBSERV` or `SYS / # / OBS TYPES`
//!   changes how the following epochs are decoded; [`ObsFile::header`] stays the file's own
//!   header) and the event itself is not an [`ObsEpoch`]. Flag 6 (cycle-slip records) is read
//!   and checked like an epoch and then dropped.
//! - **Missing values**: a blank field, or `0.0`, which RINEX 2.11 and 3.04 both define as
//!   "missing", is left out of [`SatObservation::values`]. Blank LLI/SSI digits are `None`.
//! - **Time scale**: epochs are returned as [`GpsTime`]. The time system is that of `TIME OF
//!   FIRST OBS` (or the file's satellite system when absent): GPS, Galileo, QZSS and IRNSS time
//!   are taken as GPS time; BeiDou time is shifted by +14 s; GLONASS time (UTC + 3 h) is
//!   converted with the header's `LEAP SECONDS`, and refused when that record is missing.
//! - **Navigation files**, RINEX 2.xx GPS (`N`) and 3.xx (`N`, any system): the Klobuchar
//!   coefficients (`ION ALPHA`/`ION BETA`, or `IONOSPHERIC CORR` `GPSA`/`GPSB`), `LEAP SECONDS`
//!   and every GPS record as a [`GpsEphemeris`]. RINEX 3 records of other systems are skipped by
//!   their record length (GLONASS and SBAS 4 lines, Galileo, BeiDou, QZSS and IRNSS 8), and
//!   checked to be that long. Fortran `D` exponents are read.
//! - **RINEX 4 navigation files**: `> EPH G.. LNAV` records as [`GpsEphemeris`] values and the
//!   first `> ION G.. LNAV` record as the Klobuchar coefficients; other `EPH` (CNAV, other
//!   systems), `STO`, `EOP` and `ION` records are skipped.
//! - **Compressed files**: gzip, Unix compress (`.Z`) and Hatanaka CRINEX 1.0/3.0, in any
//!   nesting, detected from the content whatever the file name ([`compressed`]); errors point
//!   into the compressed file.
//!
//! Not read: GLONASS and SBAS navigation files of RINEX 2, and navigation records other than
//! GPS LNAV.
//!
//! # Errors
//!
//! Nothing here panics on a file's content. A file that is not RINEX, of an unsupported
//! version or type, truncated (inside the header, an epoch or a navigation record), or
//! holding a line that is not what the format puts there (a non-numeric field, an unknown
//! satellite system, a date that does not exist, a non-finite number, an eccentricity outside
//! `[0, 1)`) gives a [`RinexError`] naming the file, the 1-based line and, where one field is
//! at fault, the 1-based column where that field starts.
//!
//! # Why not a crate
//!
//! The maintained georust/nav-solutions `rinex` crate was considered and not used. Measured
//! on 0.24.0 with its default features (`flate2`, `serde`), by `cargo tree -e normal,build`
//! in an empty crate: 88 crates, 38 of them not already in this workspace's `Cargo.lock`
//! (among them `hifitime` 4, `gnss-rs`, `geo`, `ublox` and `num-derive`), and a build script
//! built with `serde_json`, on a 2-core CI that builds everything cold. Its optional `nalgebra`
//! is pinned to `=0.34.0` where this workspace uses 0.35. It is MPL-2.0, reports errors
//! without a line and column, and documents gzip (feature `flate2`) and CRINEX as the
//! encodings it undoes, not Unix compress. The fixed-column formats are small enough to read
//! directly, and this reader is tested on inline texts, on the RTKLIB 0759 files and their
//! compressed renderings, and on their truncations.
//!
//! # Example
//!
//! ```
//! use estimator_models::gnss::rinex;
//! use std::path::Path;
//!
//! let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/gnss/rtklib-0759");
//! let obs = rinex::read_obs(&dir.join("07590920.05o")).unwrap();
//! assert_eq!(obs.header.marker, "0759");
//! assert_eq!(obs.epochs.len(), 120);
//! let first = &obs.epochs[0];
//! let g03 = &first.observations[0];
//! assert_eq!(g03.sat.to_string(), "G03");
//! approx::assert_relative_eq!(g03.pseudorange_l1_ca().unwrap(), 24767686.375);
//!
//! let nav = rinex::read_nav(&dir.join("07590920.05n")).unwrap();
//! assert_eq!(nav.header.leap_seconds, Some(13));
//! assert!(nav.ephemerides.iter().all(|e| e.sat.system == rinex::System::Gps));
//! ```

use std::fmt;
use std::path::Path;

use nalgebra::Vector3;

use super::compressed;
use super::ephemeris::GpsEphemeris;
use super::time::{GpsTime, SECONDS_PER_WEEK};

/// A problem in a RINEX file: where it is and what is wrong.
///
/// `line` and `column` are 1-based. `line` is 0 for a problem that is not about one line (the
/// file cannot be read); `column` is `None` when no single field is at fault.
#[derive(Debug, Clone, PartialEq)]
pub struct RinexError {
    /// The file name given to the parser (or the path read).
    pub file: String,
    /// 1-based line number; 0 when the problem is not on a line.
    pub line: usize,
    /// 1-based column where the offending field starts, when one field is at fault.
    pub column: Option<usize>,
    /// What is wrong, in words.
    pub message: String,
}

impl fmt::Display for RinexError {
    /// `file:line:col: message`, or `file:line: message` without a column, or
    /// `file: message` for line 0.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.line, self.column) {
            (0, _) => write!(f, "{}: {}", self.file, self.message),
            (line, Some(col)) => write!(f, "{}:{}:{}: {}", self.file, line, col, self.message),
            (line, None) => write!(f, "{}:{}: {}", self.file, line, self.message),
        }
    }
}

impl std::error::Error for RinexError {}

/// A satellite navigation system, as RINEX names it by one letter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum System {
    /// GPS (`G`).
    Gps,
    /// GLONASS (`R`).
    Glonass,
    /// Galileo (`E`).
    Galileo,
    /// BeiDou (`C`).
    Beidou,
    /// QZSS (`J`).
    Qzss,
    /// SBAS payloads (`S`).
    Sbas,
    /// IRNSS / NavIC (`I`).
    Irnss,
}

impl System {
    /// The system of a RINEX letter (`G`, `R`, `E`, `C`, `J`, `S`, `I`), if it is one.
    pub fn from_letter(letter: char) -> Option<System> {
        Some(match letter {
            'G' => System::Gps,
            'R' => System::Glonass,
            'E' => System::Galileo,
            'C' => System::Beidou,
            'J' => System::Qzss,
            'S' => System::Sbas,
            'I' => System::Irnss,
            _ => return None,
        })
    }

    /// The RINEX letter of the system.
    pub fn letter(self) -> char {
        match self {
            System::Gps => 'G',
            System::Glonass => 'R',
            System::Galileo => 'E',
            System::Beidou => 'C',
            System::Qzss => 'J',
            System::Sbas => 'S',
            System::Irnss => 'I',
        }
    }
}

/// A satellite: its system and its PRN (slot) number as RINEX writes it.
///
/// Displays as RINEX 3 does, letter and two digits: `G05`. Parses from that form (and the
/// RINEX 2 forms `G 5` and ` 5`, blank meaning GPS) with [`str::parse`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct SatId {
    /// The navigation system.
    pub system: System,
    /// The PRN / slot number within the system (SBAS as in RINEX: PRN − 100).
    pub prn: u8,
}

impl fmt::Display for SatId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}{:02}", self.system.letter(), self.prn)
    }
}

impl std::str::FromStr for SatId {
    type Err = String;

    /// Reads `G05`, `G 5` or ` 5` (blank system letter: GPS); PRN 1–99.
    fn from_str(s: &str) -> std::result::Result<SatId, String> {
        parse_sat(s).map_err(|m| format!("{m} in {s:?}"))
    }
}

/// The header of an observation file.
#[derive(Debug, Clone, PartialEq)]
pub struct ObsHeader {
    /// Format version, e.g. 2.10 or 3.04.
    pub version: f64,
    /// `MARKER NAME`, trimmed; empty when absent.
    pub marker: String,
    /// `APPROX POSITION XYZ` (m, ECEF), when given and not all zero.
    pub approx_position: Option<Vector3<f64>>,
    /// `ANTENNA: DELTA H/E/N` (m): height, east and north eccentricity; zero when absent.
    pub antenna_delta_hen: Vector3<f64>,
    /// `INTERVAL` (s), when given.
    pub interval: Option<f64>,
    /// Observation codes per system, in the order of the data. RINEX 3: one entry per
    /// `SYS / # / OBS TYPES`. RINEX 2 has one list for all systems; it is given for the file's
    /// system (for a mixed file, for each of GPS, GLONASS, Galileo and SBAS).
    pub obs_types: Vec<(System, Vec<String>)>,
}

/// One observation of one satellite: its code (`C1`, `L1C`, …), value and flags.
#[derive(Debug, Clone, PartialEq)]
pub struct ObsValue {
    /// The observation code as in the header (`C1`, `P2`, `C1C`, …).
    pub code: String,
    /// The value: m for pseudoranges, cycles for phases, Hz for Doppler, dB-Hz or receiver
    /// units for signal strength.
    pub value: f64,
    /// Loss-of-lock indicator (0–7), when given.
    pub lli: Option<u8>,
    /// Signal-strength indicator (1–9), when given.
    pub ssi: Option<u8>,
}

/// The observations of one satellite at one epoch: only the values present in the file.
#[derive(Debug, Clone, PartialEq)]
pub struct SatObservation {
    /// The satellite.
    pub sat: SatId,
    /// The values present (blank or 0.0 fields are left out), in header order.
    pub values: Vec<ObsValue>,
}

impl SatObservation {
    /// The value of observation `code` (`"C1"`, `"C1C"`, …), if present.
    pub fn get(&self, code: &str) -> Option<f64> {
        self.values.iter().find(|v| v.code == code).map(|v| v.value)
    }

    /// The L1 C/A pseudorange (m): `C1C` (RINEX 3) or `C1` (RINEX 2), if present.
    pub fn pseudorange_l1_ca(&self) -> Option<f64> {
        self.get("C1C").or_else(|| self.get("C1"))
    }
}

/// One observation epoch.
#[derive(Debug, Clone, PartialEq)]
pub struct ObsEpoch {
    /// Receiver time of the epoch (nominally GPS time; the receiver clock error is in it).
    pub time: GpsTime,
    /// Epoch flag: 0 OK, 1 power failure since the previous epoch (6, cycle-slip records,
    /// is dropped; 2–5 are events, not epochs).
    pub flag: u8,
    /// Receiver clock offset (s), when the file gives it.
    pub receiver_clock_offset: Option<f64>,
    /// One entry per satellite listed in the epoch, in file order.
    pub observations: Vec<SatObservation>,
}

/// A parsed observation file.
#[derive(Debug, Clone, PartialEq)]
pub struct ObsFile {
    /// The file header (records inside the data after event flags 2–5 do not change it).
    pub header: ObsHeader,
    /// The observation epochs (flags 0 and 1), in file order.
    pub epochs: Vec<ObsEpoch>,
}

/// The header of a navigation file.
#[derive(Debug, Clone, PartialEq)]
pub struct NavHeader {
    /// Format version, e.g. 2.10 or 3.04.
    pub version: f64,
    /// Klobuchar α₀…α₃ (s, s/semicircle, s/semicircle², s/semicircle³), when given (RINEX 4:
    /// from the first `> ION Gnn LNAV` record).
    pub iono_alpha: Option<[f64; 4]>,
    /// Klobuchar β₀…β₃ (s, s/semicircle, s/semicircle², s/semicircle³), when given.
    pub iono_beta: Option<[f64; 4]>,
    /// `LEAP SECONDS` (GPS − UTC, s), when given.
    pub leap_seconds: Option<i32>,
}

/// A parsed navigation file: its header and its GPS ephemerides in file order.
#[derive(Debug, Clone, PartialEq)]
pub struct NavFile {
    /// The file header.
    pub header: NavHeader,
    /// Every GPS record of the file, in file order (other systems are skipped).
    pub ephemerides: Vec<GpsEphemeris>,
}

impl NavFile {
    /// The Klobuchar (α, β) of the file, when it gives both. A solver asked for the
    /// ionosphere correction runs without it when this is `None`: the caller should say so.
    pub fn klobuchar(&self) -> Option<([f64; 4], [f64; 4])> {
        Some((self.header.iono_alpha?, self.header.iono_beta?))
    }
}

// ---------------------------------------------------------------------------------------
// Low-level field access.

type Result<T> = std::result::Result<T, RinexError>;

/// The text of a file, split into lines, with the file name for errors.
struct Source<'a> {
    file: &'a str,
    lines: Vec<&'a str>,
}

impl<'a> Source<'a> {
    fn new(text: &'a str, file: &'a str) -> Source<'a> {
        Source {
            file,
            lines: text.lines().collect(),
        }
    }

    /// An error at 0-based line index `i` and 0-based column `col`.
    fn err(&self, i: usize, col: Option<usize>, message: impl Into<String>) -> RinexError {
        RinexError {
            file: self.file.to_string(),
            line: i + 1,
            column: col.map(|c| c + 1),
            message: message.into(),
        }
    }

    /// Line `i`, or a truncation error naming `what` was being read (reported on the last line).
    fn line(&self, i: usize, what: &str) -> Result<&'a str> {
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
fn col(line: &str, start: usize, end: usize) -> &str {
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
fn label(line: &str) -> &str {
    col(line, 60, 80).trim()
}

/// A floating-point field at bytes `start..start+len`; blank gives `None`. Fortran `D`
/// exponents are accepted; non-finite values are refused.
fn float(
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
fn int(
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
fn int_in(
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
fn float_req(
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

/// A satellite identifier from 3 characters: system letter (blank: GPS) and PRN 1–99.
fn parse_sat(text: &str) -> std::result::Result<SatId, String> {
    let mut chars = text.chars();
    let letter = chars.next().ok_or("empty satellite identifier")?;
    let system = if letter == ' ' {
        System::Gps
    } else {
        System::from_letter(letter)
            .ok_or_else(|| format!("unknown satellite system letter {letter:?}"))?
    };
    let prn: u8 = chars
        .as_str()
        .trim()
        .parse()
        .map_err(|_| "satellite number is not an integer".to_string())?;
    if !(1..=99).contains(&prn) {
        return Err(format!("satellite number {prn} is outside 1..=99"));
    }
    Ok(SatId { system, prn })
}

/// A satellite identifier at bytes `start..start+3` of line `i`.
fn sat_at(src: &Source, i: usize, line: &str, start: usize) -> Result<SatId> {
    let text = col(line, start, start + 3);
    if text.len() < 3 && text.trim().is_empty() {
        return Err(src.err(i, Some(start), "satellite identifier is missing"));
    }
    parse_sat(text).map_err(|m| src.err(i, Some(start), format!("{m} in {text:?}")))
}

/// A 2-digit RINEX 2 year: 80–99 → 1980–1999, 00–79 → 2000–2079.
fn full_year(yy: i64) -> i64 {
    if yy < 80 {
        2000 + yy
    } else if yy < 100 {
        1900 + yy
    } else {
        yy
    }
}

/// The GPS time of calendar fields read from line `i`, or an error at `column`.
#[allow(clippy::too_many_arguments)]
fn calendar(
    src: &Source,
    i: usize,
    column: usize,
    year: i64,
    month: i64,
    day: i64,
    hour: i64,
    minute: i64,
    second: f64,
) -> Result<GpsTime> {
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
            Some(column),
            format!(
                "{year:04}-{month:02}-{day:02} {hour:02}:{minute:02}:{second} is not a valid GPS date and time"
            ),
        )
    })
}

/// Version and type letters from the `RINEX VERSION / TYPE` line.
struct VersionLine {
    version: f64,
    major: u32,
    file_type: char,
    system: char,
}

fn version_line(src: &Source) -> Result<VersionLine> {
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

// ---------------------------------------------------------------------------------------
// Observation files.

/// Observation types as the data records use them.
#[derive(Clone)]
enum Types {
    /// RINEX 2: one list for all systems.
    Common(Vec<String>),
    /// RINEX 3: per system.
    PerSystem(Vec<(System, Vec<String>)>),
}

impl Types {
    fn for_system(&self, system: System) -> Option<&[String]> {
        match self {
            Types::Common(list) => Some(list),
            Types::PerSystem(list) => list
                .iter()
                .find(|(s, _)| *s == system)
                .map(|(_, l)| l.as_slice()),
        }
    }
}

/// The header state that header records (in the header or after event flags) update.
struct ObsState {
    major: u32,
    header: ObsHeader,
    /// RINEX 2 types: declared count, line of the declaration, list so far.
    v2_types: Option<(usize, usize, Vec<String>)>,
    /// RINEX 3 types: per system, declared count, line of the declaration, list so far.
    v3_types: Vec<(System, usize, usize, Vec<String>)>,
    time_system: Option<String>,
    leap_seconds: Option<i64>,
}

impl ObsState {
    /// Reads one header record (line index `i`) into the state; unknown labels are ignored.
    fn apply(&mut self, src: &Source, i: usize, line: &str) -> Result<()> {
        match label(line) {
            "MARKER NAME" => self.header.marker = col(line, 0, 60).trim().to_string(),
            "APPROX POSITION XYZ" => {
                let x = float_req(src, i, line, 0, 14, "approximate X")?;
                let y = float_req(src, i, line, 14, 14, "approximate Y")?;
                let z = float_req(src, i, line, 28, 14, "approximate Z")?;
                self.header.approx_position =
                    (x != 0.0 || y != 0.0 || z != 0.0).then(|| Vector3::new(x, y, z));
            }
            "ANTENNA: DELTA H/E/N" => {
                let h = float_req(src, i, line, 0, 14, "antenna height")?;
                let e = float_req(src, i, line, 14, 14, "antenna east offset")?;
                let n = float_req(src, i, line, 28, 14, "antenna north offset")?;
                self.header.antenna_delta_hen = Vector3::new(h, e, n);
            }
            "INTERVAL" => self.header.interval = float(src, i, line, 0, 10, "interval")?,
            "LEAP SECONDS" => self.leap_seconds = int(src, i, line, 0, 6, "leap seconds")?,
            "TIME OF FIRST OBS" => {
                let ts = col(line, 48, 51).trim();
                if !ts.is_empty() {
                    self.time_system = Some(ts.to_string());
                }
            }
            "# / TYPES OF OBSERV" if self.major == 2 => self.v2_types_line(src, i, line)?,
            "SYS / # / OBS TYPES" if self.major >= 3 => self.v3_types_line(src, i, line)?,
            _ => {}
        }
        Ok(())
    }

    fn v2_types_line(&mut self, src: &Source, i: usize, line: &str) -> Result<()> {
        if let Some(n) = int(src, i, line, 0, 6, "number of observation types")? {
            let n = usize::try_from(n)
                .map_err(|_| src.err(i, Some(0), "negative number of observation types"))?;
            self.v2_types = Some((n, i, Vec::with_capacity(n)));
        }
        let Some((n, _, list)) = self.v2_types.as_mut() else {
            return Err(src.err(
                i,
                Some(0),
                "continuation of # / TYPES OF OBSERV without a count",
            ));
        };
        for k in 0..9 {
            if list.len() == *n {
                break;
            }
            let code = col(line, 6 + 6 * k, 12 + 6 * k).trim();
            if code.is_empty() {
                break;
            }
            list.push(code.to_string());
        }
        Ok(())
    }

    fn v3_types_line(&mut self, src: &Source, i: usize, line: &str) -> Result<()> {
        let letter = col(line, 0, 1);
        if !letter.trim().is_empty() {
            let c = letter.chars().next().unwrap_or(' ');
            let system = System::from_letter(c)
                .ok_or_else(|| src.err(i, Some(0), format!("unknown satellite system {c:?}")))?;
            let n = int_in(src, i, line, 3, 3, "number of observation types", 0, 999)? as usize;
            self.v3_types.retain(|(s, ..)| *s != system);
            self.v3_types.push((system, n, i, Vec::with_capacity(n)));
        }
        let Some((_, n, _, list)) = self.v3_types.last_mut() else {
            return Err(src.err(
                i,
                Some(0),
                "continuation of SYS / # / OBS TYPES without a system",
            ));
        };
        for k in 0..13 {
            if list.len() == *n {
                break;
            }
            let code = col(line, 7 + 4 * k, 10 + 4 * k).trim();
            if code.is_empty() {
                break;
            }
            list.push(code.to_string());
        }
        Ok(())
    }

    /// The decoding table, after checking every declared count was listed.
    fn types(&self, src: &Source) -> Result<Types> {
        if self.major == 2 {
            let (n, at, list) = self.v2_types.as_ref().ok_or_else(|| {
                src.err(
                    src.lines.len().saturating_sub(1),
                    None,
                    "no # / TYPES OF OBSERV record",
                )
            })?;
            if list.len() != *n {
                return Err(src.err(
                    *at,
                    Some(0),
                    format!(
                        "# / TYPES OF OBSERV declares {n} types but lists {}",
                        list.len()
                    ),
                ));
            }
            Ok(Types::Common(list.clone()))
        } else {
            if self.v3_types.is_empty() {
                return Err(src.err(
                    src.lines.len().saturating_sub(1),
                    None,
                    "no SYS / # / OBS TYPES record",
                ));
            }
            let mut out = Vec::new();
            for (system, n, at, list) in &self.v3_types {
                if list.len() != *n {
                    return Err(src.err(
                        *at,
                        Some(0),
                        format!(
                            "SYS / # / OBS TYPES declares {n} types for {} but lists {}",
                            system.letter(),
                            list.len()
                        ),
                    ));
                }
                out.push((*system, list.clone()));
            }
            Ok(Types::PerSystem(out))
        }
    }

    /// Seconds to add to the file's epoch times to get GPS time.
    fn time_offset(&self, src: &Source, file_system: char, header_end: usize) -> Result<f64> {
        let ts = self
            .time_system
            .clone()
            .unwrap_or_else(|| match file_system {
                'R' => "GLO".to_string(),
                'C' => "BDT".to_string(),
                _ => "GPS".to_string(),
            });
        match ts.as_str() {
            "GPS" | "GAL" | "QZS" | "IRN" => Ok(0.0),
            "BDT" => Ok(14.0),
            "GLO" => match self.leap_seconds {
                Some(leap) => Ok(leap as f64 - 3.0 * 3600.0),
                None => Err(src.err(
                    header_end,
                    None,
                    "GLONASS time scale needs a LEAP SECONDS record to convert to GPS time",
                )),
            },
            other => Err(src.err(
                header_end,
                None,
                format!("unsupported time system {other:?}"),
            )),
        }
    }
}

/// Parses a RINEX 2.xx, 3.xx or 4.xx observation file from its text (plain or CRINEX);
/// `file` names it in errors.
///
/// See the [module documentation](self) for what is read and how errors are reported.
pub fn parse_obs(text: &str, file: &str) -> std::result::Result<ObsFile, RinexError> {
    parse_obs_bytes(text.as_bytes(), file)
}

/// Parses an observation file from its bytes as they are on disk: plain, gzip, Unix
/// compress or CRINEX, in any nesting ([`compressed::decode`]); `file` names it in errors,
/// which point into the file as it is (see [`compressed`] for CRINEX lines).
pub fn parse_obs_bytes(bytes: &[u8], file: &str) -> std::result::Result<ObsFile, RinexError> {
    let decoded = compressed::decode(bytes, file)?;
    parse_obs_text(&decoded.text, file).map_err(|e| decoded.locate(e))
}

fn parse_obs_text(text: &str, file: &str) -> std::result::Result<ObsFile, RinexError> {
    let src = Source::new(text, file);
    let v = version_line(&src)?;
    if v.file_type != 'O' {
        return Err(src.err(
            0,
            Some(20),
            format!("not an observation file (file type {:?})", v.file_type),
        ));
    }
    let mut state = ObsState {
        major: v.major,
        header: ObsHeader {
            version: v.version,
            marker: String::new(),
            approx_position: None,
            antenna_delta_hen: Vector3::zeros(),
            interval: None,
            obs_types: Vec::new(),
        },
        v2_types: None,
        v3_types: Vec::new(),
        time_system: None,
        leap_seconds: None,
    };
    let mut i = 1;
    loop {
        let line = src.line(i, "the header (no END OF HEADER)")?;
        if label(line) == "END OF HEADER" {
            break;
        }
        state.apply(&src, i, line)?;
        i += 1;
    }
    let header_end = i;
    let mut types = state.types(&src)?;
    let offset = state.time_offset(&src, v.system, header_end)?;
    state.header.obs_types = match &types {
        Types::PerSystem(list) => list.clone(),
        Types::Common(list) => {
            let systems: &[System] = match v.system {
                'R' => &[System::Glonass],
                'E' => &[System::Galileo],
                'S' => &[System::Sbas],
                'M' => &[System::Gps, System::Glonass, System::Galileo, System::Sbas],
                _ => &[System::Gps],
            };
            systems.iter().map(|s| (*s, list.clone())).collect()
        }
    };
    let header = state.header.clone();

    let mut epochs = Vec::new();
    let mut i = header_end + 1;
    while i < src.lines.len() {
        let line = src.lines[i];
        if line.trim().is_empty() {
            i += 1;
            continue;
        }
        let head = if v.major == 2 {
            epoch_line_v2(&src, i, line)?
        } else {
            epoch_line_v3(&src, i, line)?
        };
        match head.flag {
            0 | 1 | 6 => {
                let (observations, next) = if v.major == 2 {
                    sat_records_v2(&src, i, line, head.count, &types)?
                } else {
                    sat_records_v3(&src, i, head.count, &types)?
                };
                if head.flag != 6 {
                    let time = head
                        .time
                        .ok_or_else(|| src.err(i, Some(0), "observation epoch without a time"))?
                        .add_seconds(offset);
                    epochs.push(ObsEpoch {
                        time,
                        flag: head.flag,
                        receiver_clock_offset: head.clock,
                        observations,
                    });
                }
                i = next;
            }
            _ => {
                // Events 2–5: `count` header records follow.
                for k in 1..=head.count {
                    let record = src.line(
                        i + k,
                        &format!("the header records of the event at line {}", i + 1),
                    )?;
                    state.apply(&src, i + k, record)?;
                }
                if state.v2_types.is_some() || !state.v3_types.is_empty() {
                    types = state.types(&src)?;
                }
                i += head.count + 1;
            }
        }
    }
    Ok(ObsFile { header, epochs })
}

/// Reads and parses an observation file (see [`parse_obs`]).
///
/// # Example
///
/// ```
/// use estimator_models::gnss::rinex::{read_obs, System};
/// use std::path::Path;
///
/// let path = Path::new(env!("CARGO_MANIFEST_DIR"))
///     .join("../tests/data/gnss/rtklib-0759/07590920.05o");
/// let obs = read_obs(&path).unwrap();
/// assert_eq!(obs.header.interval, Some(30.0));
/// assert_eq!(obs.header.obs_types, vec![(System::Gps, vec![
///     "L1".to_string(), "C1".to_string(), "L2".to_string(), "P2".to_string(),
/// ])]);
/// let last = obs.epochs.last().unwrap();
/// assert_eq!(last.time.week, 1316);
/// approx::assert_relative_eq!(last.time.tow, 521970.005, epsilon = 1e-9);
///
/// // A missing file is an error, not a panic.
/// assert!(read_obs(Path::new("no/such/file.05o")).is_err());
/// ```
pub fn read_obs(path: &Path) -> std::result::Result<ObsFile, RinexError> {
    let (bytes, name) = read_bytes(path)?;
    parse_obs_bytes(&bytes, &name)
}

/// The fields of an epoch line.
struct EpochHead {
    time: Option<GpsTime>,
    flag: u8,
    count: usize,
    clock: Option<f64>,
}

/// Epoch flag at byte `at`, count at `count_at..count_at+3`.
fn flag_and_count(
    src: &Source,
    i: usize,
    line: &str,
    at: usize,
    count_at: usize,
) -> Result<(u8, usize)> {
    let flag = match int(src, i, line, at, 1, "epoch flag")? {
        None => 0,
        Some(f @ 0..=6) => f as u8,
        Some(f) => {
            return Err(src.err(i, Some(at), format!("epoch flag {f} is not 0–6")));
        }
    };
    let count = int_in(src, i, line, count_at, 3, "number of satellites", 0, 999)? as usize;
    Ok((flag, count))
}

/// A RINEX 2 epoch line: ` yy mm dd hh mm ss.sssssss  f nnn` + satellites + clock offset.
fn epoch_line_v2(src: &Source, i: usize, line: &str) -> Result<EpochHead> {
    let (flag, count) = flag_and_count(src, i, line, 28, 29)?;
    let time_blank = col(line, 0, 26).trim().is_empty();
    let time = if (2..=5).contains(&flag) && time_blank {
        None
    } else {
        let yy = int_in(src, i, line, 0, 3, "year", 0, 99)?;
        let month = int_in(src, i, line, 3, 3, "month", 1, 12)?;
        let day = int_in(src, i, line, 6, 3, "day", 1, 31)?;
        let hour = int_in(src, i, line, 9, 3, "hour", 0, 23)?;
        let minute = int_in(src, i, line, 12, 3, "minute", 0, 59)?;
        let second = float_req(src, i, line, 15, 11, "second")?;
        Some(calendar(
            src,
            i,
            1,
            full_year(yy),
            month,
            day,
            hour,
            minute,
            second,
        )?)
    };
    let clock = float(src, i, line, 68, 12, "receiver clock offset")?;
    Ok(EpochHead {
        time,
        flag,
        count,
        clock,
    })
}

/// A RINEX 3 epoch line: `> yyyy mm dd hh mm ss.sssssss  f nnn      clock`.
fn epoch_line_v3(src: &Source, i: usize, line: &str) -> Result<EpochHead> {
    if !line.starts_with('>') {
        return Err(src.err(i, Some(0), "expected an epoch record starting with '>'"));
    }
    let (flag, count) = flag_and_count(src, i, line, 31, 32)?;
    let time_blank = col(line, 1, 29).trim().is_empty();
    let time = if (2..=5).contains(&flag) && time_blank {
        None
    } else {
        let year = int_in(src, i, line, 2, 4, "year", 1980, 9999)?;
        let month = int_in(src, i, line, 6, 3, "month", 1, 12)?;
        let day = int_in(src, i, line, 9, 3, "day", 1, 31)?;
        let hour = int_in(src, i, line, 12, 3, "hour", 0, 23)?;
        let minute = int_in(src, i, line, 15, 3, "minute", 0, 59)?;
        let second = float_req(src, i, line, 18, 11, "second")?;
        Some(calendar(src, i, 2, year, month, day, hour, minute, second)?)
    };
    let clock = float(src, i, line, 41, 15, "receiver clock offset")?;
    Ok(EpochHead {
        time,
        flag,
        count,
        clock,
    })
}

/// One observation field (F14.3, LLI digit, SSI digit) at byte `at` of line `i`.
fn obs_field(
    src: &Source,
    i: usize,
    line: &str,
    at: usize,
    code: &str,
) -> Result<Option<ObsValue>> {
    let Some(value) = float(src, i, line, at, 14, code)? else {
        return Ok(None);
    };
    if value == 0.0 {
        return Ok(None);
    }
    let digit = |pos: usize, what: &str| -> Result<Option<u8>> {
        match col(line, pos, pos + 1).chars().next() {
            None | Some(' ') => Ok(None),
            Some(c) => c
                .to_digit(10)
                .map(|d| Some(d as u8))
                .ok_or_else(|| src.err(i, Some(pos), format!("{what} {c:?} is not a digit"))),
        }
    };
    Ok(Some(ObsValue {
        code: code.to_string(),
        value,
        lli: digit(at + 14, "loss-of-lock indicator")?,
        ssi: digit(at + 15, "signal-strength indicator")?,
    }))
}

/// The satellite list and observation records of a RINEX 2 epoch at line `i`; returns the
/// observations and the index of the line after the epoch.
fn sat_records_v2(
    src: &Source,
    i: usize,
    line: &str,
    count: usize,
    types: &Types,
) -> Result<(Vec<SatObservation>, usize)> {
    let what = format!("the epoch at line {}", i + 1);
    let mut sats = Vec::with_capacity(count);
    let mut next = i + 1;
    let mut current = line;
    let mut at = i;
    for k in 0..count {
        if k > 0 && k % 12 == 0 {
            current = src.line(next, &what)?;
            at = next;
            next += 1;
        }
        sats.push(sat_at(src, at, current, 32 + 3 * (k % 12))?);
    }
    let mut observations = Vec::with_capacity(count);
    for sat in sats {
        let codes = types
            .for_system(sat.system)
            .ok_or_else(|| src.err(next, None, format!("no observation types for {sat}")))?;
        let lines_per_sat = codes.len().div_ceil(5).max(1);
        let mut values = Vec::with_capacity(codes.len());
        for l in 0..lines_per_sat {
            let record = src.line(next + l, &what)?;
            for (j, code) in codes.iter().enumerate().skip(5 * l).take(5) {
                if let Some(v) = obs_field(src, next + l, record, 16 * (j % 5), code)? {
                    values.push(v);
                }
            }
        }
        next += lines_per_sat;
        observations.push(SatObservation { sat, values });
    }
    Ok((observations, next))
}

/// The `count` satellite records of a RINEX 3 epoch at line `i`.
fn sat_records_v3(
    src: &Source,
    i: usize,
    count: usize,
    types: &Types,
) -> Result<(Vec<SatObservation>, usize)> {
    let what = format!("the epoch at line {}", i + 1);
    let mut observations = Vec::with_capacity(count);
    for k in 1..=count {
        let record = src.line(i + k, &what)?;
        if record.starts_with('>') {
            return Err(src.err(
                i + k,
                Some(0),
                format!(
                    "the epoch at line {} lists {count} satellites but has {} records",
                    i + 1,
                    k - 1
                ),
            ));
        }
        let sat = sat_at(src, i + k, record, 0)?;
        let codes = types.for_system(sat.system).ok_or_else(|| {
            src.err(
                i + k,
                Some(0),
                format!("no SYS / # / OBS TYPES for system {}", sat.system.letter()),
            )
        })?;
        let mut values = Vec::with_capacity(codes.len());
        for (j, code) in codes.iter().enumerate() {
            if let Some(v) = obs_field(src, i + k, record, 3 + 16 * j, code)? {
                values.push(v);
            }
        }
        observations.push(SatObservation { sat, values });
    }
    Ok((observations, i + count + 1))
}

/// Reads a file's bytes and its display name.
fn read_bytes(path: &Path) -> std::result::Result<(Vec<u8>, String), RinexError> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| RinexError {
        file: name.clone(),
        line: 0,
        column: None,
        message: format!("cannot read the file: {e}"),
    })?;
    Ok((bytes, name))
}

// ---------------------------------------------------------------------------------------
// Navigation files.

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
                let first = record[0];
                let year = int_in(src, a, first, 4, 4, "year", 1980, 9999)?;
                let month = int_in(src, a, first, 8, 3, "month", 1, 12)?;
                let day = int_in(src, a, first, 11, 3, "day", 1, 31)?;
                let hour = int_in(src, a, first, 14, 3, "hour", 0, 23)?;
                let minute = int_in(src, a, first, 17, 3, "minute", 0, 59)?;
                let second = int_in(src, a, first, 20, 3, "second", 0, 60)?;
                calendar(src, a, 4, year, month, day, hour, minute, second as f64)?;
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
        let yy = int_in(src, i, first, 2, 3, "year", 0, 99)?;
        let month = int_in(src, i, first, 5, 3, "month", 1, 12)?;
        let day = int_in(src, i, first, 8, 3, "day", 1, 31)?;
        let hour = int_in(src, i, first, 11, 3, "hour", 0, 23)?;
        let minute = int_in(src, i, first, 14, 3, "minute", 0, 59)?;
        let second = float_req(src, i, first, 17, 5, "second")?;
        let toc = calendar(src, i, 3, full_year(yy), month, day, hour, minute, second)?;
        let sat = SatId {
            system: System::Gps,
            prn,
        };
        (sat, toc, 3)
    } else {
        let sat = sat_at(src, i, first, 0)?;
        let year = int_in(src, i, first, 3, 5, "year", 1980, 9999)?;
        let month = int_in(src, i, first, 8, 3, "month", 1, 12)?;
        let day = int_in(src, i, first, 11, 3, "day", 1, 31)?;
        let hour = int_in(src, i, first, 14, 3, "hour", 0, 23)?;
        let minute = int_in(src, i, first, 17, 3, "minute", 0, 59)?;
        let second = int_in(src, i, first, 20, 3, "second", 0, 60)?;
        let toc = calendar(src, i, 4, year, month, day, hour, minute, second as f64)?;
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
    fn satellite_identifiers() {
        let g05 = SatId {
            system: System::Gps,
            prn: 5,
        };
        assert_eq!("G05".parse::<SatId>(), Ok(g05));
        assert_eq!("G 5".parse::<SatId>(), Ok(g05));
        assert_eq!(" 5".parse::<SatId>(), Ok(g05));
        assert_eq!(g05.to_string(), "G05");
        assert_eq!("R24".parse::<SatId>().unwrap().system, System::Glonass);
        assert!("X05".parse::<SatId>().is_err());
        assert!("G00".parse::<SatId>().is_err());
        assert!("G1x".parse::<SatId>().is_err());
        assert!("".parse::<SatId>().is_err());
        for s in [
            System::Gps,
            System::Glonass,
            System::Galileo,
            System::Beidou,
            System::Qzss,
            System::Sbas,
            System::Irnss,
        ] {
            assert_eq!(System::from_letter(s.letter()), Some(s));
        }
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

    #[test]
    fn rinex_4_observations_read_as_rinex_3() {
        let dir =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/gnss/rtklib-0759");
        let crx = std::fs::read(dir.join("07590920.05o.crx")).unwrap();
        let v3 = compressed::decode(&crx, "a.crx").unwrap().text;
        let v4 = v3.replacen(
            "     3.04           OBSERVATION",
            "     4.00           OBSERVATION",
            1,
        );
        assert_ne!(v3, v4);
        let a = parse_obs(&v3, "a.rnx").unwrap();
        let b = parse_obs(&v4, "b.rnx").unwrap();
        assert_eq!(b.header.version, 4.0);
        assert_eq!(a.header.obs_types, b.header.obs_types);
        assert_eq!(a.epochs, b.epochs);
        assert_eq!(b.epochs.len(), 120);
    }
}

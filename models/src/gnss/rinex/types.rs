//! What the readers return: the files, their headers, epochs and observations, satellites
//! and systems, and the located error.

use std::fmt;

use nalgebra::Vector3;

use crate::gnss::ephemeris::GpsEphemeris;
use crate::gnss::time::GpsTime;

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

/// A satellite identifier from 3 characters: system letter (blank: GPS) and PRN 1–99.
pub(super) fn parse_sat(text: &str) -> std::result::Result<SatId, String> {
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

#[cfg(test)]
mod tests {
    use super::*;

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
}

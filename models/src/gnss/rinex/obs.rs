//! Observation files: the header records, the RINEX 2 and 3 epoch lines and satellite records,
//! events, and the time scale.

use std::path::Path;

use nalgebra::Vector3;

use super::fields::{
    col, float, float_req, int, int_in, label, read_bytes, sat_at, time_fields, version_line,
    Result, Source, TimeFields,
};
use super::types::{ObsEpoch, ObsFile, ObsHeader, ObsValue, RinexError, SatObservation, System};
use crate::gnss::compressed;
use crate::gnss::time::GpsTime;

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
        push_codes(list, *n, line, 9, 6, 6, 6);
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
        push_codes(list, *n, line, 13, 7, 4, 3);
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
/// See the [module documentation](super) for what is read and how errors are reported.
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

/// Where an epoch line keeps its fields: the epoch flag and the satellite count, the span of
/// its time (blank for an event without a time), the time and the receiver clock offset
/// (byte, width).
struct EpochLine {
    flag: usize,
    count: usize,
    time_span: (usize, usize),
    time: TimeFields,
    clock: (usize, usize),
}

/// RINEX 2: ` yy mm dd hh mm ss.sssssss  f nnn` + satellites + clock offset.
const V2_EPOCH: EpochLine = EpochLine {
    flag: 28,
    count: 29,
    time_span: (0, 26),
    time: TimeFields::two_digit(0, 11, 1),
    clock: (68, 12),
};

/// RINEX 3: `> yyyy mm dd hh mm ss.sssssss  f nnn      clock`.
const V3_EPOCH: EpochLine = EpochLine {
    flag: 31,
    count: 32,
    time_span: (1, 29),
    time: TimeFields::four_digit(2, 4, 11, false, 2),
    clock: (41, 15),
};

/// A RINEX 2 epoch line.
fn epoch_line_v2(src: &Source, i: usize, line: &str) -> Result<EpochHead> {
    epoch_line(src, i, line, &V2_EPOCH)
}

/// A RINEX 3 epoch line, which starts with `>`.
fn epoch_line_v3(src: &Source, i: usize, line: &str) -> Result<EpochHead> {
    if !line.starts_with('>') {
        return Err(src.err(i, Some(0), "expected an epoch record starting with '>'"));
    }
    epoch_line(src, i, line, &V3_EPOCH)
}

/// An epoch line laid out as `e` says; an event (flags 2–5) may leave the time blank.
fn epoch_line(src: &Source, i: usize, line: &str, e: &EpochLine) -> Result<EpochHead> {
    let (flag, count) = flag_and_count(src, i, line, e.flag, e.count)?;
    let time_blank = col(line, e.time_span.0, e.time_span.1).trim().is_empty();
    let time = if (2..=5).contains(&flag) && time_blank {
        None
    } else {
        Some(time_fields(src, i, line, e.time)?)
    };
    let clock = float(src, i, line, e.clock.0, e.clock.1, "receiver clock offset")?;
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

/// Appends the observation codes of one types header line to `list`, up to `n` in all: `slots`
/// fields of `width` bytes, the first at byte `start`, one every `stride` bytes, stopping at a
/// blank field.
fn push_codes(
    list: &mut Vec<String>,
    n: usize,
    line: &str,
    slots: usize,
    start: usize,
    stride: usize,
    width: usize,
) {
    for k in 0..slots {
        if list.len() == n {
            break;
        }
        let at = start + stride * k;
        let code = col(line, at, at + width).trim();
        if code.is_empty() {
            break;
        }
        list.push(code.to_string());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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

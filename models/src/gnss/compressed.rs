//! RINEX files as archives distribute them: gzip (`.gz`), Unix compress (`.Z`) and Hatanaka's
//! Compact RINEX (CRINEX 1.0 for RINEX 2, CRINEX 3.0 for RINEX 3), each detected from the
//! content, not the file name, and undone in any nesting (`.crx.gz`, `.05d.Z`, …).
//!
//! - **gzip** (magic bytes `1f 8b`): [`flate2`]'s decoder, every member of a multi-member file.
//! - **Unix compress** (magic `1f 9d`): the LZW of `compress(1)`, 9 to 16-bit codes, block mode
//!   (code 256 clears the table) and the quirk that a change of code width skips the rest of
//!   the current group of eight codes. No maintained crate reads it: the LZW crates (`weezl`)
//!   stop at 12-bit codes and know the GIF/TIFF framings only.
//! - **CRINEX** (first line `… COMPACT RINEX FORMAT … CRINEX VERS   / TYPE`): the RINEX header
//!   is copied; each epoch line is rebuilt from its text difference (`' '` keeps the previous
//!   character, `&` is a blank, `&` or `>` in column 1 restarts the line); the receiver clock
//!   line and every observation are integers (the value × 10³, the clock × 10⁹ or × 10¹²)
//!   undone from differences of up to the order given at the start of their arc (`3&…`); LLI
//!   and SSI flags are text differences per satellite. Event epochs (flags 2–5) and the
//!   header records that follow them are copied, and a new observation-type record among them
//!   changes how the following epochs are split. The result is the RINEX text `CRX2RNX` prints
//!   (checked against it on the 0759 file), handed to the reader as a plain file would be.
//!
//! # Where errors point
//!
//! A problem in the compressed layers names the file and what went wrong; a gzip or compress
//! stream that is corrupt or ends early says at which byte. A problem in the CRINEX layer
//! names the line of the CRINEX file and the column of the field. A problem the RINEX reader
//! finds in the rebuilt text is moved back to the CRINEX file: header lines are copies, so
//! line and column are those of the CRINEX file; for a rebuilt epoch or observation line the
//! line is that of the CRINEX line it was rebuilt from (the epoch line, or the satellite's data
//! line), and the message adds the line and column in the rebuilt RINEX text. A CRINEX text
//! must end with a line end: a cut inside a data line could otherwise lose its last fields
//! unseen (CRINEX leaves out trailing fields and flags that did not change), and `compress`
//! data has no length or check that would show the cut.

use std::collections::HashMap;
use std::io::Read;

use super::rinex::RinexError;

/// One layer of encoding found on a file, outermost first in [`Decoded::layers`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layer {
    /// gzip (`.gz`).
    Gzip,
    /// Unix `compress` LZW (`.Z`).
    UnixCompress,
    /// Hatanaka Compact RINEX, of the given major version (1 for RINEX 2, 3 for RINEX 3).
    Crinex(u8),
}

/// Where a line of the decoded text came from in a CRINEX file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Origin {
    /// 1-based line of the CRINEX text.
    line: usize,
    /// The line is a copy (header, event records): columns are the same.
    verbatim: bool,
}

/// A file's text with its encodings undone.
#[derive(Debug, Clone, PartialEq)]
pub struct Decoded {
    /// The RINEX text.
    pub text: String,
    /// The encodings that were undone, outermost first (empty for a plain file).
    pub layers: Vec<Layer>,
    /// For a CRINEX file: the origin of each line of `text`.
    origins: Option<Vec<Origin>>,
}

impl Decoded {
    /// Moves an error found in [`Decoded::text`] to the file as it is on disk (see the
    /// [module documentation](self)); an error of a plain file is returned as it is.
    pub fn locate(&self, e: RinexError) -> RinexError {
        let Some(origins) = &self.origins else {
            return e;
        };
        let Some(o) = e.line.checked_sub(1).and_then(|i| origins.get(i)) else {
            return e;
        };
        if o.verbatim {
            return RinexError { line: o.line, ..e };
        }
        let at = match e.column {
            Some(c) => format!("line {}, column {c}", e.line),
            None => format!("line {}", e.line),
        };
        RinexError {
            line: o.line,
            column: None,
            message: format!("{} (decompressed RINEX {at})", e.message),
            ..e
        }
    }
}

/// The error of a layer that is about bytes, not lines.
fn stream_error(file: &str, message: String) -> RinexError {
    RinexError {
        file: file.to_string(),
        line: 0,
        column: None,
        message,
    }
}

/// Undoes gzip, compress and CRINEX, in whatever nesting the content shows; `file` names the
/// file in errors.
///
/// # Example
///
/// ```
/// use estimator_models::gnss::compressed::{decode, Layer};
///
/// let crx = "1.0                 COMPACT RINEX FORMAT                    CRINEX VERS   / TYPE
/// RNX2CRX ver.4.1.0                       24-Dec-26 04:07     CRINEX PROG / DATE
///      2.10           OBSERVATION DATA    G (GPS)             RINEX VERSION / TYPE
///      1    C1                                                # / TYPES OF OBSERV
///                                                             END OF HEADER
/// &05  4  2  0  0  0.0000000  0  1G 3
///
/// 3&24767686375
///                 3
///
/// 1000
/// ";
/// let d = decode(crx.as_bytes(), "x.05d").unwrap();
/// assert_eq!(d.layers, vec![Layer::Crinex(1)]);
/// let lines: Vec<&str> = d.text.lines().collect();
/// assert_eq!(lines[3], " 05  4  2  0  0  0.0000000  0  1G 3");
/// assert_eq!(lines[4], "  24767686.375");
/// assert_eq!(lines[5], " 05  4  2  0  0 30.0000000  0  1G 3");
/// assert_eq!(lines[6], "  24767687.375");
/// ```
pub fn decode(bytes: &[u8], file: &str) -> Result<Decoded, RinexError> {
    let mut layers = Vec::new();
    let mut data: std::borrow::Cow<[u8]> = bytes.into();
    loop {
        match data.get(..2) {
            Some([0x1f, 0x8b]) => {
                data = gunzip(&data, file)?.into();
                layers.push(Layer::Gzip);
            }
            Some([0x1f, 0x9d]) => {
                data = uncompress(&data)
                    .map_err(|m| stream_error(file, format!("Unix compress (.Z) data: {m}")))?
                    .into();
                layers.push(Layer::UnixCompress);
            }
            _ => break,
        }
        if layers.len() > 8 {
            return Err(stream_error(
                file,
                "more than 8 nested compression layers".into(),
            ));
        }
    }
    let text = String::from_utf8_lossy(&data).into_owned();
    let first = text.lines().next().unwrap_or("");
    if first.contains("COMPACT RINEX FORMAT")
        || first.get(60..).unwrap_or("").trim() == "CRINEX VERS   / TYPE"
    {
        let (text, origins, version) = crinex(&text, file)?;
        layers.push(Layer::Crinex(version));
        return Ok(Decoded {
            text,
            layers,
            origins: Some(origins),
        });
    }
    Ok(Decoded {
        text,
        layers,
        origins: None,
    })
}

/// A reader that counts the bytes taken from it.
struct Counting<'a> {
    inner: &'a [u8],
    taken: usize,
}

impl Read for Counting<'_> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.taken += n;
        Ok(n)
    }
}

fn gunzip(data: &[u8], file: &str) -> Result<Vec<u8>, RinexError> {
    let mut counting = Counting {
        inner: data,
        taken: 0,
    };
    let mut out = Vec::new();
    let result = flate2::read::MultiGzDecoder::new(&mut counting).read_to_end(&mut out);
    match result {
        Ok(_) => Ok(out),
        Err(e) => {
            let why = if e.kind() == std::io::ErrorKind::UnexpectedEof {
                "ends early (truncated file?)".to_string()
            } else {
                format!("is corrupt ({e})")
            };
            Err(stream_error(
                file,
                format!(
                    "gzip data {why}: error at compressed byte {} of {}, after {} bytes decompressed",
                    counting.taken,
                    data.len(),
                    out.len()
                ),
            ))
        }
    }
}

/// Decompresses `compress(1)` data (magic `1f 9d`).
fn uncompress(data: &[u8]) -> Result<Vec<u8>, String> {
    let flags = *data.get(2).ok_or("the 3-byte header is incomplete")?;
    let max_bits = u32::from(flags & 0x1f);
    let block_mode = flags & 0x80 != 0;
    if !(9..=16).contains(&max_bits) {
        return Err(format!(
            "header byte 3: maximum code width {max_bits} bits is outside 9..=16"
        ));
    }
    let body = &data[3..];
    let total_bits = body.len() * 8;
    let mut pos = 0usize; // bit position in body
    let mut bits = 9u32;
    let mut in_group = 0usize; // codes read at this width since the last width change
    let first_free = if block_mode { 257 } else { 256 };
    let mut next = first_free;
    let mut prefix = vec![0u16; 1 << 16];
    let mut suffix = vec![0u8; 1 << 16];
    for (k, s) in suffix.iter_mut().enumerate().take(256) {
        *s = k as u8;
    }
    let mut prev: Option<usize> = None;
    let mut out = Vec::with_capacity(data.len() * 3);
    let mut stack = Vec::new();
    // Skips the rest of the current group of eight codes (a group is `bits` bytes).
    let skip_group = |pos: &mut usize, in_group: &mut usize, bits: u32| {
        let left = (8 - *in_group % 8) % 8;
        *pos += left * bits as usize;
        *in_group = 0;
    };
    loop {
        if next >= (1 << bits) && bits < max_bits {
            skip_group(&mut pos, &mut in_group, bits);
            bits += 1;
        }
        if pos + bits as usize > total_bits {
            break;
        }
        // LSB-first code of `bits` bits at bit `pos`.
        let mut code = 0usize;
        for b in 0..bits as usize {
            let p = pos + b;
            code |= usize::from((body[p / 8] >> (p % 8)) & 1) << b;
        }
        let at_byte = 3 + pos / 8;
        pos += bits as usize;
        in_group += 1;
        if block_mode && code == 256 {
            skip_group(&mut pos, &mut in_group, bits);
            bits = 9;
            next = first_free;
            prev = None;
            continue;
        }
        let Some(p) = prev else {
            if code > 255 {
                return Err(format!(
                    "code {code} at byte {at_byte} where a literal byte must come (corrupt data)"
                ));
            }
            out.push(code as u8);
            prev = Some(code);
            continue;
        };
        if code > next || (code == next && next >= 1 << max_bits) {
            return Err(format!(
                "code {code} at byte {at_byte} is not yet defined (corrupt data)"
            ));
        }
        // The string of `code` (for the code being defined: prev's string and its first byte).
        stack.clear();
        let mut c = if code == next { p } else { code };
        while c >= 256 {
            stack.push(suffix[c]);
            c = usize::from(prefix[c]);
        }
        stack.push(c as u8);
        let first_byte = c as u8;
        out.extend(stack.iter().rev());
        if code == next {
            out.push(first_byte);
        }
        if next < 1 << max_bits {
            prefix[next] = p as u16;
            suffix[next] = first_byte;
            next += 1;
        }
        prev = Some(code);
    }
    Ok(out)
}

// ---------------------------------------------------------------------------------------
// CRINEX.

/// The differencing state of one integer series (an observable of a satellite, or the clock).
#[derive(Debug, Clone)]
struct Series {
    /// u[0] is the last value, u[k] its k-th difference.
    u: [i64; 6],
    /// Order reached in this arc.
    order: usize,
    /// The arc's order (given at its start).
    arc_order: usize,
}

impl Series {
    /// Reads a field: `k&v` starts an arc of order k at v, a plain integer is the next
    /// difference; returns the value.
    fn step(prev: Option<&Series>, field: &str) -> Result<Series, String> {
        if let Some((k, v)) = field.split_once('&') {
            let arc_order: usize = k
                .parse()
                .ok()
                .filter(|k| (0..=5).contains(k))
                .ok_or_else(|| format!("arc order {k:?} is not 0..=5"))?;
            let v: i64 = v.parse().map_err(|_| format!("{v:?} is not an integer"))?;
            let mut u = [0; 6];
            u[0] = v;
            return Ok(Series {
                u,
                order: 0,
                arc_order,
            });
        }
        let d: i64 = field
            .parse()
            .map_err(|_| format!("{field:?} is not an integer or an arc start k&value"))?;
        let mut s = prev.cloned().ok_or_else(|| {
            format!("difference {field:?} without the start of its arc (k&value)")
        })?;
        if s.order < s.arc_order {
            s.order += 1;
        }
        let m = s.order;
        if m == 0 {
            return Err(format!("difference {field:?} in an arc of order 0"));
        }
        s.u[m] = d;
        for k in (0..m).rev() {
            s.u[k] = s.u[k]
                .checked_add(s.u[k + 1])
                .ok_or_else(|| format!("the value overflows at {field:?}"))?;
        }
        Ok(s)
    }
}

/// Repairs `old` by the text difference `diff`: `' '` keeps a character, `&` is a blank.
fn repair(old: &str, diff: &str) -> String {
    let mut out: Vec<char> = old.chars().collect();
    for (k, c) in diff.chars().enumerate() {
        let new = match c {
            ' ' => {
                if k < out.len() {
                    continue;
                }
                ' '
            }
            '&' => ' ',
            c => c,
        };
        if k < out.len() {
            out[k] = new;
        } else {
            out.push(new);
        }
    }
    out.into_iter().collect()
}

/// A value × 10^`decimals` as fixed-point text (`24767686375`, 3 → `24767686.375`).
fn fixed(v: i64, decimals: u32) -> String {
    let scale = 10u64.pow(decimals);
    let a = v.unsigned_abs();
    let sign = if v < 0 { "-" } else { "" };
    format!(
        "{sign}{}.{:0width$}",
        a / scale,
        a % scale,
        width = decimals as usize
    )
}

/// The observation-type counts of the RINEX header lines seen so far.
#[derive(Default)]
struct TypeCounts {
    /// RINEX 2: one count for every system.
    common: Option<usize>,
    /// RINEX 3: per system letter.
    per_system: HashMap<char, usize>,
    /// RINEX 3: the system whose continuation lines may follow.
    last_system: Option<char>,
}

impl TypeCounts {
    fn apply(&mut self, line: &str) {
        let label = line.get(60..).unwrap_or("").trim();
        if label == "# / TYPES OF OBSERV" {
            if let Ok(n) = line.get(..6).unwrap_or("").trim().parse() {
                self.common = Some(n);
            }
        } else if label == "SYS / # / OBS TYPES" {
            let letter = line.chars().next().unwrap_or(' ');
            if letter != ' ' {
                if let Ok(n) = line.get(3..6).unwrap_or("").trim().parse() {
                    self.per_system.insert(letter, n);
                    self.last_system = Some(letter);
                }
            }
        }
    }

    fn count(&self, sat: &str) -> Option<usize> {
        match self.common {
            Some(n) => Some(n),
            None => {
                let letter = sat.chars().next().unwrap_or(' ');
                self.per_system.get(&letter).copied()
            }
        }
    }
}

/// The per-satellite state between epochs: each observable's series and the flag text.
#[derive(Clone, Default)]
struct SatState {
    series: Vec<Option<Series>>,
    flags: String,
}

/// Decodes a CRINEX text: the RINEX text, the origin of each of its lines, and the major
/// CRINEX version.
fn crinex(text: &str, file: &str) -> Result<(String, Vec<Origin>, u8), RinexError> {
    let lines: Vec<&str> = text.lines().collect();
    let err = |i: usize, col: Option<usize>, m: String| RinexError {
        file: file.to_string(),
        line: i + 1,
        column: col.map(|c| c + 1),
        message: m,
    };
    // A cut inside a data line would silently drop its trailing fields and flags (they may be
    // left out when unchanged), so a CRINEX text must end with a line end, as CRX2RNX's do.
    if !text.ends_with('\n') {
        return Err(err(
            lines.len().saturating_sub(1),
            None,
            "the CRINEX file does not end with a line end (truncated?)".into(),
        ));
    }
    let version_text = lines[0].get(..20).unwrap_or(lines[0]).trim();
    let version: u8 = match version_text {
        "1.0" => 1,
        "3.0" => 3,
        v => {
            return Err(err(
                0,
                Some(0),
                format!("unsupported CRINEX version {v:?} (1.0 and 3.0 are read)"),
            ))
        }
    };
    let mut out = String::with_capacity(text.len() * 3);
    let mut origins = Vec::new();
    let mut push = |out: &mut String, line: &str, i: usize, verbatim: bool| {
        out.push_str(line.trim_end());
        out.push('\n');
        origins.push(Origin {
            line: i + 1,
            verbatim,
        });
    };
    // Header: line 2 is `CRINEX PROG / DATE`, then the RINEX header as it is.
    let mut types = TypeCounts::default();
    let mut i = 2;
    loop {
        let line = lines.get(i).ok_or_else(|| {
            err(
                lines.len().saturating_sub(1),
                None,
                "CRINEX file ends inside the RINEX header (no END OF HEADER)".into(),
            )
        })?;
        if i == 2 {
            let rinex_major = line.get(..9).unwrap_or("").trim().chars().next();
            let expected = if version == 1 { '2' } else { '3' };
            let ok = match rinex_major {
                Some('2') => version == 1,
                Some('3') | Some('4') => version == 3,
                _ => false,
            };
            if !ok {
                return Err(err(
                    i,
                    Some(0),
                    format!(
                        "CRINEX {version_text} holds RINEX {expected}.xx, but this header says version {:?}",
                        line.get(..9).unwrap_or("").trim()
                    ),
                ));
            }
        }
        types.apply(line);
        push(&mut out, line, i, true);
        i += 1;
        if line.get(60..).unwrap_or("").trim() == "END OF HEADER" {
            break;
        }
    }

    let (flag_at, sats_at) = if version == 1 { (28, 32) } else { (31, 41) };
    let mut epoch = String::new();
    let mut clock: Option<Series> = None;
    let mut states: HashMap<String, SatState> = HashMap::new();
    while i < lines.len() {
        let line = lines[i];
        let epoch_i = i;
        let restart = if version == 1 {
            line.starts_with('&')
        } else {
            line.starts_with('>')
        };
        if restart {
            epoch = if version == 1 {
                format!(" {}", &line[1..])
            } else {
                line.to_string()
            };
        } else if epoch.is_empty() {
            return Err(err(
                i,
                Some(0),
                format!(
                    "expected an epoch line starting with {:?} (the first epoch is not a difference)",
                    if version == 1 { '&' } else { '>' }
                ),
            ));
        } else {
            epoch = repair(&epoch, line);
        }
        let field = |at: usize, len: usize| epoch.get(at..at + len).unwrap_or("").trim();
        let flag: u8 = match field(flag_at, 1) {
            "" => 0,
            f => f
                .parse()
                .ok()
                .filter(|f| *f <= 6)
                .ok_or_else(|| err(i, Some(flag_at), format!("epoch flag {f:?} is not 0–6")))?,
        };
        let count: usize = field(flag_at + 1, 3).parse().map_err(|_| {
            err(
                i,
                Some(flag_at + 1),
                format!(
                    "number of satellites {:?} is not an integer",
                    field(flag_at + 1, 3)
                ),
            )
        })?;
        i += 1;
        if (2..=5).contains(&flag) {
            // An event: the epoch line and `count` header records, as they are.
            push(
                &mut out,
                epoch.get(..sats_at).unwrap_or(&epoch),
                epoch_i,
                false,
            );
            for k in 0..count {
                let record = lines.get(i + k).ok_or_else(|| {
                    err(
                        lines.len() - 1,
                        None,
                        format!(
                            "file ends inside the header records of the event at line {}",
                            epoch_i + 1
                        ),
                    )
                })?;
                types.apply(record);
                push(&mut out, record, i + k, true);
            }
            i += count;
            // The following epoch starts anew.
            epoch.clear();
            continue;
        }
        let sat_list = epoch.get(sats_at..).unwrap_or("");
        if sat_list.len() < 3 * count {
            return Err(err(
                epoch_i,
                Some(sats_at),
                format!(
                    "the epoch lists {} satellites where its count says {count}",
                    sat_list.len() / 3
                ),
            ));
        }
        let sats: Vec<String> = (0..count)
            .map(|k| sat_list[3 * k..3 * k + 3].to_string())
            .collect();
        // The receiver clock line.
        let clock_line = *lines.get(i).ok_or_else(|| {
            err(
                lines.len() - 1,
                None,
                format!(
                    "file ends inside the epoch at line {} (no clock line)",
                    epoch_i + 1
                ),
            )
        })?;
        let clock_text = clock_line.trim();
        clock = if clock_text.is_empty() {
            None
        } else {
            Some(
                Series::step(clock.as_ref(), clock_text)
                    .map_err(|m| err(i, Some(0), format!("receiver clock: {m}")))?,
            )
        };
        i += 1;
        // The epoch line of the RINEX text.
        let head = epoch.get(..sats_at).unwrap_or(&epoch);
        let clock_text = clock.as_ref().map(|c| {
            if version == 1 {
                format!("{:>12}", fixed(c.u[0], 9))
            } else {
                format!("{:>15}", fixed(c.u[0], 12))
            }
        });
        if version == 1 {
            for (k, chunk) in sats.chunks(12).enumerate() {
                let mut l = if k == 0 {
                    format!("{head:<32}")
                } else {
                    " ".repeat(32)
                };
                l.push_str(&chunk.concat());
                if k == 0 {
                    if let Some(c) = &clock_text {
                        l = format!("{l:<68}{c}");
                    }
                }
                push(&mut out, &l, epoch_i, false);
            }
            if sats.is_empty() {
                push(&mut out, head, epoch_i, false);
            }
        } else {
            let mut l = format!("{:<35}", head.get(..35).unwrap_or(head));
            if let Some(c) = &clock_text {
                l = format!("{l:<41}{c}");
            }
            push(&mut out, &l, epoch_i, false);
        }
        // The satellites' data lines.
        let mut next_states = HashMap::with_capacity(sats.len());
        for sat in &sats {
            let n = types.count(sat).ok_or_else(|| {
                err(
                    epoch_i,
                    Some(sats_at),
                    format!("no observation types for satellite {sat:?}"),
                )
            })?;
            let data = *lines.get(i).ok_or_else(|| {
                err(
                    lines.len() - 1,
                    None,
                    format!(
                        "file ends inside the epoch at line {} (no data line for {sat})",
                        epoch_i + 1
                    ),
                )
            })?;
            let prev = states.get(sat);
            let mut state = SatState {
                series: vec![None; n],
                flags: prev.map(|p| p.flags.clone()).unwrap_or_default(),
            };
            let mut rest = data;
            let mut column = 0;
            let mut values = vec![None; n];
            for (k, value) in values.iter_mut().enumerate() {
                if rest.is_empty() && column >= data.len() {
                    break;
                }
                let (field, after) = match rest.split_once(' ') {
                    Some((f, a)) => (f, Some(a)),
                    None => (rest, None),
                };
                if !field.is_empty() {
                    let p = prev.and_then(|p| p.series.get(k)).and_then(|s| s.as_ref());
                    let s = Series::step(p, field).map_err(|m| {
                        err(i, Some(column), format!("{sat} observation {}: {m}", k + 1))
                    })?;
                    *value = Some(s.u[0]);
                    state.series[k] = Some(s);
                }
                column += field.len() + 1;
                match after {
                    Some(a) => rest = a,
                    None => {
                        rest = "";
                        column = data.len() + 1;
                    }
                }
            }
            state.flags = repair(&state.flags, rest);
            let flags: Vec<char> = state.flags.chars().collect();
            let flag = |k: usize| flags.get(k).copied().unwrap_or(' ');
            let mut fields = Vec::with_capacity(n);
            for (k, v) in values.iter().enumerate() {
                fields.push(match v {
                    Some(v) => format!("{:>14}{}{}", fixed(*v, 3), flag(2 * k), flag(2 * k + 1)),
                    None => " ".repeat(16),
                });
            }
            if version == 1 {
                for chunk in fields.chunks(5) {
                    push(&mut out, &chunk.concat(), i, false);
                }
                if fields.is_empty() {
                    push(&mut out, "", i, false);
                }
            } else {
                push(&mut out, &format!("{sat}{}", fields.concat()), i, false);
            }
            next_states.insert(sat.clone(), state);
            i += 1;
        }
        states = next_states;
    }
    Ok((out, origins, version))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_differences_keep_blank_and_extend() {
        assert_eq!(repair("abc", " x"), "axc");
        assert_eq!(repair("abc", "&"), " bc");
        assert_eq!(repair("ab", "  cd&e"), "abcd e");
        assert_eq!(repair("", "08&7&&"), "08 7  ");
    }

    #[test]
    fn series_undo_differences_of_the_arc_order() {
        // Values 10, 13, 19, 28, 40: first differences 3, 6, 9, 12; second 3, 3, 3;
        // third 0, 0. An arc of order 3 sends 3&10, 3, 3, 0, 0.
        let mut s = Series::step(None, "3&10").unwrap();
        let mut got = vec![s.u[0]];
        for d in ["3", "3", "0", "0"] {
            s = Series::step(Some(&s), d).unwrap();
            got.push(s.u[0]);
        }
        assert_eq!(got, [10, 13, 19, 28, 40]);
        assert!(Series::step(None, "5").is_err());
        assert!(Series::step(None, "9&1").is_err());
        assert!(Series::step(Some(&s), "x").is_err());
    }

    #[test]
    fn fixed_point_text() {
        assert_eq!(fixed(24767686375, 3), "24767686.375");
        assert_eq!(fixed(-691177898, 3), "-691177.898");
        assert_eq!(fixed(-5, 3), "-0.005");
        assert_eq!(fixed(1234, 9), "0.000001234");
    }

    #[test]
    fn unix_compress_round_trip_of_a_known_stream() {
        // `ncompress.compress(b"TOBEORNOTTOBEORTOBEORNOT")` (PyPI ncompress 1.0.2, the C code of compress 4.2).
        let z = [
            0x1f, 0x9d, 0x90, 0x54, 0x9e, 0x08, 0x29, 0xf2, 0x44, 0x8a, 0x93, 0x27, 0x54, 0x02,
            0x0e, 0x2c, 0xa8, 0x90, 0xa0, 0x41, 0x84,
        ];
        let out = uncompress(&z).unwrap();
        assert_eq!(String::from_utf8(out).unwrap(), "TOBEORNOTTOBEORTOBEORNOT");
        assert!(uncompress(&[0x1f, 0x9d]).is_err());
        assert!(uncompress(&[0x1f, 0x9d, 0x88, 0xff, 0xff]).is_err());
    }
}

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
//! [`GpsTime`]: super::time::GpsTime
//! [`GpsEphemeris`]: super::ephemeris::GpsEphemeris
//! [`compressed`]: super::compressed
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

mod fields;
mod nav;
mod obs;
mod types;

pub use nav::{parse_nav, parse_nav_bytes, read_nav};
pub use obs::{parse_obs, parse_obs_bytes, read_obs};
pub use types::{
    NavFile, NavHeader, ObsEpoch, ObsFile, ObsHeader, ObsValue, RinexError, SatId, SatObservation,
    System,
};

//! The fixtures' paths and texts, and small builders of RINEX lines.

use std::path::PathBuf;

use estimator_models::gnss::rinex::{SatId, System};

pub fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("data/gnss/rtklib-0759")
        .join(name)
}

pub fn obs_text() -> String {
    std::fs::read_to_string(data("07590920.05o")).unwrap()
}

pub fn nav_text() -> String {
    std::fs::read_to_string(data("07590920.05n")).unwrap()
}

pub fn gps(prn: u8) -> SatId {
    SatId {
        system: System::Gps,
        prn,
    }
}

/// A header line: content padded to 60 columns, then the label.
pub fn hl(content: &str, label: &str) -> String {
    format!("{content:<60}{label}\n")
}

pub fn strings(list: &[&str]) -> Vec<String> {
    list.iter().map(|s| s.to_string()).collect()
}

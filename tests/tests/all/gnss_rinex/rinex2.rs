//! RINEX 2 features on small inline files.

use estimator_models::gnss::rinex::{parse_nav, parse_obs, read_nav, read_obs, SatId, System};
use nalgebra::Vector3;

use super::support::{data, gps, hl, nav_text, obs_text};

/// A RINEX 2.11 mixed header with 7 observation types (two data lines per satellite).
fn v2_header() -> String {
    [
        hl(
            "     2.11           OBSERVATION DATA    M (MIXED)",
            "RINEX VERSION / TYPE",
        ),
        hl("SITE", "MARKER NAME"),
        hl(
            "        1.2340        0.0100       -0.0200",
            "ANTENNA: DELTA H/E/N",
        ),
        hl(
            "     7    C1    L1    L2    P2    D1    S1    S2",
            "# / TYPES OF OBSERV",
        ),
        hl("     1.000", "INTERVAL"),
        hl(
            "  2010     1     1     0     0    0.0000000     GPS",
            "TIME OF FIRST OBS",
        ),
        hl("", "END OF HEADER"),
    ]
    .concat()
}

/// One 7-type satellite record (two lines) with a C1 of `c1` and an S2 of 45.
fn two_line_record(c1: f64) -> String {
    format!(
        "{c1:14.3}  {:14.3}1 {:14.3}  {:14.3}  {:14.3}  \n{:14.3}  {:14.3} 7\n",
        1.5e8,
        1.2e8,
        c1 + 1.0,
        -123.25,
        48.0,
        45.0
    )
}

#[test]
fn v2_more_than_12_satellites_and_5_types() {
    let mut text = v2_header();
    // 14 satellites: 12 on the epoch line, 2 on a continuation line; a receiver clock offset.
    text.push_str(
        " 10  1  1  0  0  0.0000000  0 14G01G02G03G04G05G06G07G08G09G10G11G12-0.000123456\n",
    );
    text.push_str("                                R01S20\n");
    for k in 0..14 {
        text.push_str(&two_line_record(2.0e7 + k as f64));
    }
    let obs = parse_obs(&text, "mixed.10o").unwrap();
    let h = &obs.header;
    assert_eq!(h.antenna_delta_hen, Vector3::new(1.234, 0.01, -0.02));
    assert_eq!(h.approx_position, None);
    // A mixed RINEX 2 file: the one list serves GPS, GLONASS, Galileo and SBAS.
    assert_eq!(h.obs_types.len(), 4);
    assert!(h.obs_types.iter().all(|(_, t)| t.len() == 7));
    let e = &obs.epochs[0];
    assert_eq!(e.receiver_clock_offset, Some(-0.000123456));
    assert_eq!(e.observations.len(), 14);
    assert_eq!(
        e.observations[12].sat,
        SatId {
            system: System::Glonass,
            prn: 1
        }
    );
    assert_eq!(
        e.observations[13].sat,
        SatId {
            system: System::Sbas,
            prn: 20
        }
    );
    for (k, o) in e.observations.iter().enumerate() {
        assert_eq!(o.get("C1"), Some(2.0e7 + k as f64));
        assert_eq!(o.get("P2"), Some(2.0e7 + k as f64 + 1.0));
        assert_eq!(o.get("D1"), Some(-123.25));
        assert_eq!(o.get("S2"), Some(45.0));
        assert_eq!(o.values[1].lli, Some(1));
        assert_eq!(o.values[6].ssi, Some(7));
        assert_eq!(o.values.len(), 7);
    }
}

#[test]
fn v2_blank_and_zero_values_are_missing_and_short_lines_are_blank() {
    let mut text = v2_header();
    text.push_str(" 10  1  1  0  0  1.0000000  0  3G01 05G07\n");
    // G01: C1 only; the rest of the line and the second line blank (empty line).
    text.push_str(&format!("{:14.3}\n\n", 2.1e7));
    // G05 (written ` 05`: blank system is GPS): L1 written as 0.000 (missing), P2 present.
    text.push_str(&format!(
        "{:14.3}  {:14.3}  {:14.3}  {:14.3}\n\n",
        2.2e7,
        0.0,
        0.0,
        2.2e7 + 2.0
    ));
    // G07: nothing on the first line, S2 on the second.
    text.push_str(&format!("\n{:14.3}  {:14.3}\n", 0.0, 40.0));
    let obs = parse_obs(&text, "blanks.10o").unwrap();
    let sats = &obs.epochs[0].observations;
    assert_eq!(sats.len(), 3);
    assert_eq!(sats[0].values.len(), 1);
    assert_eq!(sats[0].pseudorange_l1_ca(), Some(2.1e7));
    assert_eq!(sats[1].sat, gps(5));
    assert_eq!(sats[1].get("L1"), None);
    assert_eq!(sats[1].get("P2"), Some(2.2e7 + 2.0));
    assert_eq!(sats[2].values.len(), 1);
    assert_eq!(sats[2].get("S2"), Some(40.0));
    assert_eq!(sats[2].pseudorange_l1_ca(), None);
}

#[test]
fn v2_event_flags() {
    let mut text = v2_header();
    // Power failure (flag 1): an epoch, kept.
    text.push_str(" 10  1  1  0  0  1.0000000  1  1G01\n");
    text.push_str(&two_line_record(2.0e7));
    // New site occupation (flag 3) with three header records: a new marker, and new
    // observation types (C1 P2 only) that decode the following epochs.
    text.push_str(" 10  1  1  0  0  2.0000000  3  3\n");
    text.push_str(&hl("NEWSITE", "MARKER NAME"));
    text.push_str(&hl("     2    C1    P2", "# / TYPES OF OBSERV"));
    text.push_str(&hl("NEW OCCUPATION", "COMMENT"));
    text.push_str(" 10  1  1  0  0  3.0000000  0  1G02\n");
    text.push_str(&format!("{:14.3}  {:14.3}  \n", 2.3e7, 2.3e7 + 3.0));
    // External event (flag 5) with a blank time and no records; antenna moving (flag 2).
    text.push_str("                            5  0\n");
    text.push_str(" 10  1  1  0  0  4.0000000  2  0\n");
    // Cycle-slip records (flag 6): read like an epoch, dropped.
    text.push_str(" 10  1  1  0  0  5.0000000  6  1G02\n");
    text.push_str(&format!("{:14.3}  {:14.3}  \n", 1.0, 0.0));
    // Header information (flag 4) with more types than one line holds (continuation).
    text.push_str(" 10  1  1  0  0  6.0000000  4  2\n");
    text.push_str(&hl(
        "    10    C1    L1    L2    P2    D1    S1    S2    C2    D2",
        "# / TYPES OF OBSERV",
    ));
    text.push_str(&hl("          L5", "# / TYPES OF OBSERV"));
    text.push_str(" 10  1  1  0  0  7.0000000  0  1G03\n");
    text.push_str(&format!(
        "{:14.3}\n{}{:14.3}  {:14.3}\n",
        2.4e7,
        " ".repeat(48),
        1.0,
        2.0
    ));
    let obs = parse_obs(&text, "events.10o").unwrap();
    assert_eq!(obs.epochs.len(), 3);
    assert_eq!(obs.epochs[0].flag, 1);
    assert_eq!(obs.epochs[0].observations[0].values.len(), 7);
    assert_eq!(obs.epochs[1].observations[0].get("P2"), Some(2.3e7 + 3.0));
    assert_eq!(obs.epochs[1].observations[0].values.len(), 2);
    let g03 = &obs.epochs[2].observations[0];
    assert_eq!(g03.get("C1"), Some(2.4e7));
    assert_eq!(g03.get("D2"), Some(1.0));
    assert_eq!(g03.get("L5"), Some(2.0));
    assert_eq!(obs.epochs[2].time.tow, 432007.0);
    // The file header is what the header said.
    assert_eq!(obs.header.marker, "SITE");
    assert_eq!(obs.header.obs_types[0].1.len(), 7);
}

#[test]
fn crlf_line_ends_and_trailing_blank_lines() {
    let text = obs_text().replace('\n', "\r\n") + "\r\n\r\n";
    let a = parse_obs(&text, "crlf.05o").unwrap();
    let b = read_obs(&data("07590920.05o")).unwrap();
    assert_eq!(a, b);
    let nav = nav_text().replace('\n', "\r\n");
    assert_eq!(
        parse_nav(&nav, "crlf.05n").unwrap(),
        read_nav(&data("07590920.05n")).unwrap()
    );
}

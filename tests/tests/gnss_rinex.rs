//! RINEX reading: the RTKLIB 0759 files against their README and the files' own text, a
//! hand-written RINEX 3 rendering of the same epochs, RINEX 2 features on small inline files,
//! errors with line and column, and truncations and corruptions that must not panic.

use std::path::PathBuf;

use estimator_models::gnss::rinex::{
    parse_nav, parse_obs, read_nav, read_obs, ObsFile, RinexError, SatId, System,
};
use estimator_models::gnss::time::GpsTime;
use nalgebra::Vector3;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("data/gnss/rtklib-0759")
        .join(name)
}

fn obs_text() -> String {
    std::fs::read_to_string(data("07590920.05o")).unwrap()
}

fn nav_text() -> String {
    std::fs::read_to_string(data("07590920.05n")).unwrap()
}

fn gps(prn: u8) -> SatId {
    SatId {
        system: System::Gps,
        prn,
    }
}

/// A header line: content padded to 60 columns, then the label.
fn hl(content: &str, label: &str) -> String {
    format!("{content:<60}{label}\n")
}

fn strings(list: &[&str]) -> Vec<String> {
    list.iter().map(|s| s.to_string()).collect()
}

// ---------------------------------------------------------------------------------------
// The real files against the data README.

#[test]
fn obs_header_matches_the_readme() {
    let obs = read_obs(&data("07590920.05o")).unwrap();
    let h = &obs.header;
    assert_eq!(h.version, 2.10);
    assert_eq!(h.marker, "0759");
    assert_eq!(
        h.approx_position,
        Some(Vector3::new(-3976219.5082, 3382372.5671, 3652512.9849))
    );
    assert_eq!(h.antenna_delta_hen, Vector3::zeros());
    assert_eq!(h.interval, Some(30.0));
    assert_eq!(
        h.obs_types,
        vec![(System::Gps, strings(&["L1", "C1", "L2", "P2"]))]
    );
}

#[test]
fn obs_epochs_match_the_readme() {
    let obs = read_obs(&data("07590920.05o")).unwrap();
    // 120 epochs at 30 s from 00:00:00 to 00:59:30 GPST, week 1316, TOW 518400 to 521970.
    assert_eq!(obs.epochs.len(), 120);
    let t0 = GpsTime::from_calendar(2005, 4, 2, 0, 0, 0.0).unwrap();
    assert_eq!(
        t0,
        GpsTime {
            week: 1316,
            tow: 518400.0
        }
    );
    for (k, epoch) in obs.epochs.iter().enumerate() {
        assert_eq!(epoch.flag, 0);
        // Time tags carry receiver clock offsets of a few ms (README: `00 59 30.0050000`).
        let nominal = t0.add_seconds(30.0 * k as f64);
        assert!(epoch.time.diff(&nominal).abs() < 0.01, "epoch {k}");
        // 7 to 9 GPS satellites per epoch, each with a C1 pseudorange in range.
        let n = epoch.observations.len();
        assert!((7..=9).contains(&n), "epoch {k}: {n} satellites");
        for sat in &epoch.observations {
            assert_eq!(sat.sat.system, System::Gps);
            let c1 = sat.pseudorange_l1_ca().unwrap();
            assert!((1.9e7..2.7e7).contains(&c1), "{}: C1 {c1}", sat.sat);
        }
        assert_eq!(epoch.receiver_clock_offset, None);
    }
    let last = obs.epochs.last().unwrap();
    assert_eq!(last.time.week, 1316);
    assert!((last.time.tow - 521970.005).abs() < 1e-9);
}

#[test]
fn first_epoch_values_as_in_the_file() {
    let obs = read_obs(&data("07590920.05o")).unwrap();
    let e = &obs.epochs[0];
    let sats: Vec<String> = e.observations.iter().map(|o| o.sat.to_string()).collect();
    assert_eq!(
        sats,
        ["G03", "G07", "G08", "G11", "G19", "G20", "G24", "G28"]
    );
    // Line 19: `  55923622.160    24767686.375    43647388.2424   24767684.8224`.
    let g03 = &e.observations[0];
    assert_eq!(g03.get("L1"), Some(55923622.160));
    assert_eq!(g03.get("C1"), Some(24767686.375));
    assert_eq!(g03.get("L2"), Some(43647388.242));
    assert_eq!(g03.get("P2"), Some(24767684.822));
    assert_eq!(g03.get("C1C"), None);
    // L1 and C1 have blank flags; L2 and P2 carry LLI 4 (anti-spoofing on).
    assert_eq!((g03.values[0].lli, g03.values[0].ssi), (None, None));
    assert_eq!((g03.values[2].lli, g03.values[2].ssi), (Some(4), None));
    assert_eq!((g03.values[3].lli, g03.values[3].ssi), (Some(4), None));
    // A negative phase: G07 L1 `   -691177.898`.
    assert_eq!(e.observations[1].get("L1"), Some(-691177.898));
}

#[test]
fn nav_header_and_records_as_in_the_file() {
    let nav = read_nav(&data("07590920.05n")).unwrap();
    let h = &nav.header;
    assert_eq!(h.version, 2.10);
    assert_eq!(
        h.iono_alpha,
        Some([1.1180e-08, 1.4900e-08, -5.9600e-08, -5.9600e-08])
    );
    assert_eq!(
        h.iono_beta,
        Some([8.8060e+04, 1.6380e+04, -1.9660e+05, -1.3110e+05])
    );
    assert_eq!(h.leap_seconds, Some(13));
    // (1308 lines − 12 header lines) / 8 lines per record.
    assert_eq!(nav.ephemerides.len(), 162);
    assert!(nav.ephemerides.iter().all(|e| e.sat.system == System::Gps));

    // The first record, G01 at 2005-04-02 02:00:00, field by field from lines 13–20.
    let e = &nav.ephemerides[0];
    assert_eq!(e.sat, gps(1));
    assert_eq!(
        e.toc,
        GpsTime {
            week: 1316,
            tow: 525600.0
        }
    );
    assert_eq!(
        e.toe,
        GpsTime {
            week: 1316,
            tow: 525600.0
        }
    );
    assert_eq!(e.af0, 3.966595977540e-04);
    assert_eq!(e.af1, 1.705302565820e-12);
    assert_eq!(e.af2, 0.0);
    assert_eq!(e.iode, 140.0);
    assert_eq!(e.crs, -5.218750000000e+01);
    assert_eq!(e.delta_n, 4.026596389650e-09);
    assert_eq!(e.m0, 2.871534990340e+00);
    assert_eq!(e.cuc, -2.676621079440e-06);
    assert_eq!(e.e, 5.957618006510e-03);
    assert_eq!(e.cus, 4.174187779430e-06);
    assert_eq!(e.sqrt_a, 5.153636478420e+03);
    assert_eq!(e.cic, 1.061707735060e-07);
    assert_eq!(e.omega0, -2.493184817740e+00);
    assert_eq!(e.cis, -9.313225746150e-08);
    assert_eq!(e.i0, 9.833919144490e-01);
    assert_eq!(e.crc, 3.093750000000e+02);
    assert_eq!(e.omega, -1.650496813270e+00);
    assert_eq!(e.omega_dot, -7.889971342930e-09);
    assert_eq!(e.idot, -8.571785642400e-12);
    assert_eq!(e.sv_accuracy, 1.0);
    assert_eq!(e.health, 0.0);
    assert_eq!(e.tgd, -3.259629011150e-09);
    assert_eq!(e.iodc, 396.0);
    // The toc of 03:59:44 for G05 (a record with seconds).
    let g05 = nav.ephemerides.iter().find(|e| e.sat == gps(5)).unwrap();
    assert_eq!(
        g05.toc,
        GpsTime::from_calendar(2005, 4, 2, 3, 59, 44.0).unwrap()
    );
}

#[test]
fn nav_records_across_the_week_boundary() {
    // Records at 2005-04-03 00:00 carry week 1317: toc and toe are both its start.
    let nav = read_nav(&data("07590920.05n")).unwrap();
    let next_week: Vec<_> = nav
        .ephemerides
        .iter()
        .filter(|e| e.toc.week == 1317)
        .collect();
    assert!(!next_week.is_empty());
    for e in next_week {
        assert_eq!(
            e.toc,
            GpsTime {
                week: 1317,
                tow: 0.0
            }
        );
        assert_eq!(e.toe, e.toc);
    }
    // In this file every toe equals its toc, also for the records of Saturday 23:59:44
    // (G20, G24: tow 604784 of week 1316) just before the boundary.
    for e in &nav.ephemerides {
        assert_eq!(e.toe, e.toc, "{} at {:?}", e.sat, e.toc);
    }
    assert!(nav.ephemerides.iter().any(|e| e.toc
        == GpsTime {
            week: 1316,
            tow: 604784.0
        }));
}

#[test]
fn nav_toe_week_is_placed_near_toc() {
    // A record whose week field disagrees with toc by one week (as some writers emit at the
    // boundary) gets the toe nearest toc.
    let text = nav_text();
    let lines: Vec<&str> = text.lines().collect();
    let mut edited: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
    // Record 1 (G01, toc Saturday 02:00): claim week 1317 for its toe.
    edited[17] = edited[17].replace("1.316000000000D+03", "1.317000000000D+03");
    let nav = parse_nav(&edited.join("\n"), "edited.05n").unwrap();
    assert_eq!(
        nav.ephemerides[0].toe,
        GpsTime {
            week: 1316,
            tow: 525600.0
        }
    );
}

// ---------------------------------------------------------------------------------------
// RINEX 3 rendering of the first two epochs, by hand from the v2 values (RINEX 3.04: an
// epoch line `> yyyy mm dd hh mm ss.sssssss  f nnn`, then one line per satellite: the
// satellite `Gnn` and the observations in the F14.3 I1 I1 layout of RINEX 2). The v2 codes
// map to L1C C1C L2W C2W (C/A on L1, semi-codeless P(Y) on L2). A GLONASS satellite with 14
// observation types (a continuation line in the header) is added in the second epoch.

const V3_OBS: &str =
    "     3.04           OBSERVATION DATA    M                   RINEX VERSION / TYPE
hand-written        test                20240101 000000 UTC PGM / RUN BY / DATE
0759                                                        MARKER NAME
 -3976219.5082  3382372.5671  3652512.9849                  APPROX POSITION XYZ
        0.0000        0.0000        0.0000                  ANTENNA: DELTA H/E/N
G    4 L1C C1C L2W C2W                                      SYS / # / OBS TYPES
R   14 C1C L1C D1C S1C C1P L1P D1P S1P C2C L2C D2C S2C C2P  SYS / # / OBS TYPES
       L2P                                                  SYS / # / OBS TYPES
    30.000                                                  INTERVAL
  2005     4     2     0     0    0.0000000     GPS         TIME OF FIRST OBS
                                                            END OF HEADER
> 2005 04 02 00 00  0.0000000  0  8
G03  55923622.160    24767686.375    43647388.2424   24767684.8224
G07   -691177.898    24361933.475     -537007.1404   24361930.5994
G08  17984490.035    23407378.219    14018464.8094   23407374.3204
G11   7712103.227    20311445.258     6019854.6424   20311439.4424
G19  36724126.590    22613015.950    28621450.8274   22613010.1104
G20  -5764048.758    21565852.190    -4479034.4614   21565847.2294
G24  -2292750.457    22276378.821    -1749426.2014   22276375.7484
G28  -5448227.324    21543408.487    -4238014.2094   21543403.0464
> 2005 04 02 00 00 30.0000000  0  9
G03  56072048.441    24795930.671    43763044.9694   24795930.1344
G07   -701908.445    24359892.126     -545368.5974   24359888.4314
G08  18124616.266    23434043.135    14127654.0224   23434039.2244
G11   7810398.266    20330150.234     6096448.1554   20330144.4164
G19  36849597.566    22636892.095    28719220.3774   22636886.2564
G20  -5778656.855    21563073.027    -4490417.3744   21563067.9984
G24  -2293622.109    22276213.129    -1750105.3924   22276210.0134
G28  -5446877.656    21543665.837    -4236962.5144   21543659.9384
";

/// The GLONASS record of the second epoch: C1C with LLI 7, twelve blank fields, L2P with LLI 6.
fn v3_obs_text() -> String {
    format!(
        "{V3_OBS}R05{:14.3}7 {}{:14.3}6 \n",
        21000000.0,
        " ".repeat(16 * 12),
        21000001.5
    )
}

#[test]
fn v3_rendering_parses_to_the_same_observations() {
    let v2 = read_obs(&data("07590920.05o")).unwrap();
    let v3 = parse_obs(&v3_obs_text(), "hand.rnx").unwrap();
    assert_eq!(v3.header.version, 3.04);
    assert_eq!(v3.header.marker, "0759");
    assert_eq!(v3.header.approx_position, v2.header.approx_position);
    assert_eq!(v3.header.interval, Some(30.0));
    assert_eq!(
        v3.header.obs_types[0],
        (System::Gps, strings(&["L1C", "C1C", "L2W", "C2W"]))
    );
    assert_eq!(v3.header.obs_types[1].0, System::Glonass);
    assert_eq!(v3.header.obs_types[1].1.len(), 14);
    assert_eq!(v3.header.obs_types[1].1[13], "L2P");
    assert_eq!(v3.epochs.len(), 2);

    let v3_code = |c: &str| match c {
        "L1" => "L1C",
        "C1" => "C1C",
        "L2" => "L2W",
        "P2" => "C2W",
        _ => unreachable!(),
    };
    for (a, b) in v2.epochs.iter().zip(&v3.epochs) {
        assert_eq!(a.time, b.time);
        assert_eq!(a.flag, b.flag);
        let gps_b: Vec<_> = b
            .observations
            .iter()
            .filter(|o| o.sat.system == System::Gps)
            .collect();
        assert_eq!(a.observations.len(), gps_b.len());
        for (sa, sb) in a.observations.iter().zip(gps_b) {
            assert_eq!(sa.sat, sb.sat);
            assert_eq!(sa.pseudorange_l1_ca(), sb.pseudorange_l1_ca());
            assert_eq!(sa.values.len(), sb.values.len());
            for (va, vb) in sa.values.iter().zip(&sb.values) {
                assert_eq!(v3_code(&va.code), vb.code);
                assert_eq!((va.value, va.lli, va.ssi), (vb.value, vb.lli, vb.ssi));
            }
        }
    }
    // The GLONASS satellite: only its first (C1C, LLI 7) and last (L2P, LLI 6) values.
    let r05 = v3.epochs[1].observations.last().unwrap();
    assert_eq!(r05.sat.to_string(), "R05");
    assert_eq!(r05.values.len(), 2);
    assert_eq!(r05.get("C1C"), Some(21000000.0));
    assert_eq!(r05.values[0].lli, Some(7));
    assert_eq!(r05.get("L2P"), Some(21000001.5));
    assert_eq!(r05.values[1].lli, Some(6));
    assert_eq!(r05.pseudorange_l1_ca(), Some(21000000.0));
}

#[test]
fn v3_epoch_with_clock_offset_events_and_time_systems() {
    let start = hl(
        "     3.04           OBSERVATION DATA    G",
        "RINEX VERSION / TYPE",
    ) + &hl("G    2 C1C L1C", "SYS / # / OBS TYPES");
    let end = hl("", "END OF HEADER");
    let header = format!("{start}{end}");
    let body = format!(
        "\
> 2005 04 02 00 00  0.0000000  1  1       0.000123456789
G05  20000000.000
> 2005 04 02 00 00 10.0000000  4  2
{}{}\
>                              5  0
> 2005 04 02 00 00 20.0000000  6  1
G05         1.000
> 2005 04 02 00 00 30.0000000  0  2
G05  20000030.000    99999999.9991
E11  23000000.000    25000000.000
",
        hl("E    2 C1C C5Q", "SYS / # / OBS TYPES"),
        hl("COMMENT LINE", "COMMENT")
    );
    let obs = parse_obs(&format!("{header}{body}"), "events.rnx").unwrap();
    // Flag 1 kept with its clock offset; the header event, the blank-time external event and
    // the cycle-slip record are not epochs; the header event's new Galileo types decode E11.
    assert_eq!(obs.epochs.len(), 2);
    assert_eq!(obs.epochs[0].flag, 1);
    assert_eq!(obs.epochs[0].receiver_clock_offset, Some(0.000123456789));
    assert_eq!(obs.epochs[0].observations[0].get("C1C"), Some(2e7));
    let last = &obs.epochs[1];
    assert_eq!(last.time.tow, 518430.0);
    assert_eq!(last.observations[0].get("L1C"), Some(99999999.999));
    assert_eq!(last.observations[0].values[1].lli, Some(1));
    let e11 = &last.observations[1];
    assert_eq!(e11.sat.system, System::Galileo);
    assert_eq!(e11.get("C5Q"), Some(2.5e7));
    // The file header is the file's own: GPS only.
    assert_eq!(obs.header.obs_types.len(), 1);

    // BeiDou time is 14 s behind GPS time; GLONASS time needs LEAP SECONDS.
    let first_obs = |ts: &str| {
        hl(
            &format!("  2005     4     2     0     0    0.0000000     {ts}"),
            "TIME OF FIRST OBS",
        )
    };
    let bdt = format!("{start}{}{end}", first_obs("BDT"));
    let obs = parse_obs(
        &format!("{bdt}> 2005 04 02 00 00  0.0000000  0  0\n"),
        "b.rnx",
    )
    .unwrap();
    assert_eq!(obs.epochs[0].time.tow, 518414.0);
    let glo = format!("{start}{}{end}", first_obs("GLO"));
    let err = parse_obs(
        &format!("{glo}> 2005 04 02 00 00  0.0000000  0  0\n"),
        "g.rnx",
    )
    .unwrap_err();
    assert!(err.message.contains("LEAP SECONDS"), "{err}");
    let glo_leap = format!(
        "{start}{}{}{end}",
        first_obs("GLO"),
        hl("    13", "LEAP SECONDS")
    );
    let obs = parse_obs(
        &format!("{glo_leap}> 2005 04 02 03 00  0.0000000  0  0\n"),
        "g.rnx",
    )
    .unwrap();
    assert_eq!(obs.epochs[0].time.tow, 518413.0);
}

// ---------------------------------------------------------------------------------------
// RINEX 2 features on small inline files.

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

// ---------------------------------------------------------------------------------------
// RINEX 3 navigation: GPS records read, other systems skipped by their length.

/// A RINEX 3.04 mixed navigation file: a GLONASS record (4 lines), the GPS record of the
/// szymon2024/gps-labs lab02 worked example (G04, 2024-03-07 02:00), a Galileo record
/// (8 lines) and an SBAS record (4 lines).
pub const V3_NAV: &str =
    "     3.04           N: GNSS NAV DATA    M: MIXED            RINEX VERSION / TYPE
GPSA   1.1176E-08  1.4901E-08 -5.9605E-08 -1.1921E-07       IONOSPHERIC CORR
GPSB   9.0112E+04  1.6384E+04 -1.9661E+05 -6.5536E+04       IONOSPHERIC CORR
GAL    2.9250E+01  3.1250E-01 -3.8910E-03  0.0000E+00       IONOSPHERIC CORR
    18                                                      LEAP SECONDS
                                                            END OF HEADER
R01 2024 03 07 01 45 00 -.150897726417E-04 -.909494701773E-12  .540000000000E+04
      .102284833984E+05 -.284361839294E+01  .186264514923E-08  .000000000000E+00
     -.201308007813E+05  .250911712646E+00  .000000000000E+00  .100000000000E+01
      .988759765625E+04  .290298461914E+01 -.279396772385E-08  .000000000000E+00
G04 2024 03 07 02 00 00  .308765098453E-03  .920863385545E-11  .000000000000E+00
      .193000000000E+03 -.124500000000E+03  .405088302125E-08 -.737165210118E+00
     -.653602182865E-05  .286289479118E-02  .105816870928E-04  .515358529663E+04
      .352800000000E+06  .707805156708E-07 -.630216885486E+00 -.111758708954E-07
      .964607313389E+00  .177375000000E+03 -.295549664704E+01 -.776710924556E-08
     -.107147320259E-10  .100000000000E+01  .230400000000E+04  .000000000000E+00
      .200000000000E+01  .000000000000E+00 -.465661287308E-08  .705000000000E+03
      .348786000000E+06  .000000000000E+00
E11 2024 03 07 02 00 00 -.123456789012E-03 -.123456789012E-11  .000000000000E+00
      .100000000000E+02  .100000000000E+02  .100000000000E-08  .100000000000E+01
      .100000000000E-05  .100000000000E-03  .100000000000E-05  .544062000000E+04
      .352800000000E+06  .100000000000E-07  .100000000000E+01  .100000000000E-07
      .980000000000E+00  .100000000000E+03  .100000000000E+01 -.500000000000E-08
      .100000000000E-10  .516000000000E+03  .230400000000E+04  .000000000000E+00
      .312000000000E+01  .000000000000E+00  .100000000000E-08  .100000000000E-08
      .349000000000E+06
S20 2024 03 07 02 00 00  .000000000000E+00  .000000000000E+00  .349000000000E+06
      .400000000000E+05  .000000000000E+00  .000000000000E+00  .630000000000E+02
      .000000000000E+00  .000000000000E+00  .000000000000E+00  .327670000000E+05
      .000000000000E+00  .000000000000E+00  .000000000000E+00  .000000000000E+00
";

#[test]
fn v3_nav_reads_gps_and_skips_the_others() {
    let nav = parse_nav(V3_NAV, "mixed.rnx").unwrap();
    assert_eq!(nav.header.version, 3.04);
    assert_eq!(
        nav.header.iono_alpha,
        Some([1.1176e-08, 1.4901e-08, -5.9605e-08, -1.1921e-07])
    );
    assert_eq!(
        nav.header.iono_beta,
        Some([9.0112e+04, 1.6384e+04, -1.9661e+05, -6.5536e+04])
    );
    assert_eq!(nav.header.leap_seconds, Some(18));
    assert_eq!(nav.ephemerides.len(), 1);
    let e = &nav.ephemerides[0];
    assert_eq!(e.sat, gps(4));
    assert_eq!(
        e.toc,
        GpsTime {
            week: 2304,
            tow: 352800.0
        }
    );
    assert_eq!(e.toe, e.toc);
    assert_eq!(e.sqrt_a, 0.515358529663e+04);
    assert_eq!(e.sv_accuracy, 2.0);
    assert_eq!(e.iodc, 705.0);
    assert_eq!(e.tgd, -0.465661287308e-08);
}

#[test]
fn v3_nav_short_foreign_record_is_an_error() {
    // Drop the last line of the GLONASS record: the next record starts too early.
    let text = V3_NAV.replace(
        "      .988759765625E+04  .290298461914E+01 -.279396772385E-08  .000000000000E+00\n",
        "",
    );
    let err = parse_nav(&text, "short.rnx").unwrap_err();
    assert_eq!((err.line, err.column), (10, Some(1)));
    assert!(err.message.contains("has only 3"), "{err}");
}

// ---------------------------------------------------------------------------------------
// Errors: file, 1-based line and column.

fn obs_err(text: &str) -> RinexError {
    parse_obs(text, "bad.05o").unwrap_err()
}

fn nav_err(text: &str) -> RinexError {
    parse_nav(text, "bad.05n").unwrap_err()
}

#[test]
fn error_display_names_file_line_and_column() {
    let e = RinexError {
        file: "a.05o".into(),
        line: 12,
        column: Some(33),
        message: "oops".into(),
    };
    assert_eq!(e.to_string(), "a.05o:12:33: oops");
    let e = RinexError { column: None, ..e };
    assert_eq!(e.to_string(), "a.05o:12: oops");
    let e = RinexError { line: 0, ..e };
    assert_eq!(e.to_string(), "a.05o: oops");
    let boxed: Box<dyn std::error::Error> = Box::new(e);
    assert!(boxed.to_string().contains("oops"));
}

#[test]
fn errors_for_wrong_files_and_versions() {
    let obs = obs_text();
    let nav = nav_text();
    let e = obs_err("");
    assert_eq!((e.line, e.message.as_str()), (1, "empty file"));
    let e = obs_err("hello world\n");
    assert_eq!((e.line, e.column), (1, Some(61)));
    assert!(e.message.contains("not a RINEX file"));
    // Version 5.00 and 1.0 are refused at column 1 (4.xx observation files are read as 3.xx).
    for v in ["     5.00", "     1.00"] {
        let e = obs_err(&obs.replacen("     2.10", v, 1));
        assert_eq!((e.line, e.column), (1, Some(1)), "{e}");
        assert!(e.message.contains("unsupported RINEX version"), "{e}");
    }
    let e = obs_err(&obs.replacen("     2.10", "     x.10", 1));
    assert_eq!((e.line, e.column), (1, Some(1)));
    // A navigation file given as observations and back: file type at column 21.
    let e = obs_err(&nav);
    assert_eq!((e.line, e.column), (1, Some(21)));
    assert!(e.message.contains("not an observation file"), "{e}");
    let e = nav_err(&obs);
    assert_eq!((e.line, e.column), (1, Some(21)));
    let e = nav_err(&nav.replacen("N: GPS NAV DATA", "G: GLONASS NAV ", 1));
    assert!(e.message.contains("only GPS"), "{e}");
    // Hatanaka: a CRINEX header cut after its first line.
    let e = obs_err(
        "1.0                 COMPACT RINEX FORMAT                    CRINEX VERS   / TYPE\n",
    );
    assert!(
        e.message
            .contains("CRINEX file ends inside the RINEX header"),
        "{e}"
    );
    assert_eq!(e.line, 1);
    // Missing files.
    let e = read_nav(std::path::Path::new("/no/such/file.05n")).unwrap_err();
    assert_eq!(e.line, 0);
    assert!(
        e.to_string().starts_with("/no/such/file.05n: cannot read"),
        "{e}"
    );
}

#[test]
fn errors_for_truncated_files() {
    let obs = obs_text();
    let lines: Vec<&str> = obs.lines().collect();
    // Inside the header.
    let e = obs_err(&lines[..10].join("\n"));
    assert_eq!(e.line, 10);
    assert!(e.message.contains("END OF HEADER"), "{e}");
    // Inside an epoch: the epoch at line 18 has 8 satellite lines (19–26); cut after 21.
    let e = obs_err(&lines[..21].join("\n"));
    assert_eq!(e.line, 21);
    assert!(e.message.contains("epoch at line 18"), "{e}");
    assert!(e.message.contains("truncated"), "{e}");
    // At an epoch boundary the prefix is a valid, shorter file.
    let ok = parse_obs(&lines[..26].join("\n"), "cut.05o").unwrap();
    assert_eq!(ok.epochs.len(), 1);

    let nav = nav_text();
    let lines: Vec<&str> = nav.lines().collect();
    let e = nav_err(&lines[..15].join("\n"));
    assert_eq!(e.line, 15);
    assert!(e.message.contains("navigation record at line 13"), "{e}");
    let ok = parse_nav(&lines[..20].join("\n"), "cut.05n").unwrap();
    assert_eq!(ok.ephemerides.len(), 1);
}

#[test]
fn errors_for_garbage_and_non_numeric_fields() {
    let obs = obs_text();
    let mut lines: Vec<String> = obs.lines().map(String::from).collect();
    // A garbage line where an epoch line belongs (line 27).
    let mut bad = lines.clone();
    bad[26] = "this is not an epoch line".into();
    let e = obs_err(&bad.join("\n"));
    assert_eq!(e.line, 27);
    assert!(e.column.is_some());
    // A non-numeric pseudorange: line 19, the C1 field at column 17.
    let mut bad = lines.clone();
    bad[18] = bad[18].replacen("24767686.375", "2476x686.375", 1);
    let e = obs_err(&bad.join("\n"));
    assert_eq!((e.line, e.column), (19, Some(17)), "{e}");
    assert!(e.message.contains("C1"), "{e}");
    // A bad LLI digit at column 47 of line 19.
    let mut bad = lines.clone();
    bad[18] = bad[18].replacen("43647388.2424", "43647388.242X", 1);
    let e = obs_err(&bad.join("\n"));
    assert_eq!((e.line, e.column), (19, Some(47)), "{e}");
    // An unknown satellite system in the epoch's list (column 33 + 3k).
    let mut bad = lines.clone();
    bad[17] = bad[17].replacen("G 7", "X 7", 1);
    let e = obs_err(&bad.join("\n"));
    assert_eq!((e.line, e.column), (18, Some(36)), "{e}");
    // A date that does not exist: 2005-02-30.
    let mut bad = lines.clone();
    bad[17] = bad[17].replacen(" 05  4  2", " 05  2 30", 1);
    let e = obs_err(&bad.join("\n"));
    assert_eq!(e.line, 18);
    assert!(e.message.contains("not a valid GPS date"), "{e}");
    // An epoch flag of 9.
    let mut bad = lines.clone();
    bad[17].replace_range(28..29, "9");
    let e = obs_err(&bad.join("\n"));
    assert_eq!((e.line, e.column), (18, Some(29)), "{e}");
    // A non-ASCII character inside a field is an error, not a panic.
    lines[18] = lines[18].replacen("55923622.160", "55923622.1é0", 1);
    let e = obs_err(&lines.join("\n"));
    assert_eq!(e.line, 19);
    // Declared 4 types, listed 3.
    let e = obs_err(&obs.replacen(
        "    4    L1    C1    L2    P2",
        "    4    L1    C1    L2      ",
        1,
    ));
    assert_eq!(e.line, 12);
    assert!(e.message.contains("declares 4"), "{e}");

    let nav = nav_text();
    let lines: Vec<String> = nav.lines().map(String::from).collect();
    // Non-numeric sqrt(A): line 15, column 61.
    let mut bad = lines.clone();
    bad[14] = bad[14].replacen("5.153636478420D+03", "5.15363647842OD+03", 1);
    let e = nav_err(&bad.join("\n"));
    assert_eq!((e.line, e.column), (15, Some(61)), "{e}");
    assert!(e.message.contains("sqrt(A)"), "{e}");
    // Eccentricity 1.5: line 15, column 23.
    let mut bad = lines.clone();
    bad[14] = bad[14].replacen("5.957618006510D-03", "1.500000000000D+00", 1);
    let e = nav_err(&bad.join("\n"));
    assert_eq!((e.line, e.column), (15, Some(23)), "{e}");
    // A blank required field (M0 at line 14, column 61).
    let mut bad = lines.clone();
    bad[13].truncate(60);
    let e = nav_err(&bad.join("\n"));
    assert_eq!((e.line, e.column), (14, Some(61)), "{e}");
    assert!(e.message.contains("missing"), "{e}");
    // Not finite.
    let mut bad = lines.clone();
    bad[13] = bad[13].replacen("2.871534990340D+00", "               NaN", 1);
    let e = nav_err(&bad.join("\n"));
    assert_eq!((e.line, e.column), (14, Some(61)), "{e}");
    // Garbage instead of the ION ALPHA numbers.
    let mut bad = lines.clone();
    bad[7] = bad[7].replacen("1.1180D-08", "1.1180Q-08", 1);
    let e = nav_err(&bad.join("\n"));
    assert_eq!((e.line, e.column), (8, Some(3)), "{e}");
}

// ---------------------------------------------------------------------------------------
// Fuzz-ish: truncations and corruptions of the real files never panic.

fn cut_points(len: usize) -> Vec<usize> {
    let mut rng = StdRng::seed_from_u64(0x0759);
    let mut cuts: Vec<usize> = (0..40).map(|_| rng.gen_range(0..=len)).collect();
    cuts.extend([0, 1, 80, 81, 500, len / 2, len - 1, len]);
    cuts
}

/// Parses `text` cut at `at` (moved back to a char boundary): Ok or Err, never a panic.
fn prefix(text: &str, mut at: usize) -> &str {
    while !text.is_char_boundary(at) {
        at -= 1;
    }
    &text[..at]
}

#[test]
fn truncations_never_panic() {
    let obs = obs_text();
    let full = parse_obs(&obs, "full.05o").unwrap();
    for at in cut_points(obs.len()) {
        if let Ok(f) = parse_obs(prefix(&obs, at), "cut.05o") {
            // A prefix that parses holds a prefix of the epochs (the last possibly with
            // fewer values, when the cut fell inside its last line).
            assert!(f.epochs.len() <= full.epochs.len());
            check_prefix(&f, &full);
        }
    }
    let nav = nav_text();
    let full = parse_nav(&nav, "full.05n").unwrap();
    for at in cut_points(nav.len()) {
        if let Ok(f) = parse_nav(prefix(&nav, at), "cut.05n") {
            assert!(f.ephemerides.len() <= full.ephemerides.len());
        }
    }
}

fn check_prefix(part: &ObsFile, full: &ObsFile) {
    assert_eq!(part.header, full.header);
    for (a, b) in part.epochs.iter().zip(&full.epochs) {
        assert_eq!(a.time, b.time);
        assert_eq!(a.observations.len(), b.observations.len());
    }
}

#[test]
fn corruptions_never_panic() {
    let mut rng = StdRng::seed_from_u64(4);
    let replacements = [
        "x",
        " ",
        "9",
        "-",
        ".",
        "D",
        "é",
        "\n",
        "",
        ">",
        "G",
        "END OF HEADER",
    ];
    for text in [obs_text(), nav_text()] {
        for _ in 0..150 {
            let mut at = rng.gen_range(0..text.len());
            while !text.is_char_boundary(at) {
                at -= 1;
            }
            let with = replacements[rng.gen_range(0..replacements.len())];
            let mut t = text.clone();
            t.replace_range(at..at + 1, with);
            // Either result is fine; a panic fails the test.
            let _ = parse_obs(&t, "c.05o");
            let _ = parse_nav(&t, "c.05n");
        }
        // Lines deleted or duplicated.
        let lines: Vec<&str> = text.lines().collect();
        for _ in 0..30 {
            let k = rng.gen_range(0..lines.len());
            let mut edited = lines.clone();
            if rng.gen_bool(0.5) {
                edited.remove(k);
            } else {
                edited.insert(k, lines[k]);
            }
            let t = edited.join("\n");
            let _ = parse_obs(&t, "d.05o");
            let _ = parse_nav(&t, "d.05n");
        }
    }
}

#[test]
fn every_line_boundary_cut_is_a_valid_file_or_a_truncation_error() {
    // Cutting after any whole line: inside the header or inside a record it is an error
    // that says the file ends there (on the last line kept); at a record boundary it is a
    // valid shorter file.
    let obs = obs_text();
    let lines: Vec<&str> = obs.lines().collect();
    // Record boundaries, found here from the columns alone: after the 17 header lines, an
    // epoch line is followed by one line per satellite (4 types fit on one line), and an
    // event line (flag 4, blank time: the file has three "RINEX FILE SPLICE" comments) by
    // its header records; either way the count is in columns 30-32.
    let mut boundaries = vec![17];
    let mut events = 0;
    while *boundaries.last().unwrap() < lines.len() {
        let i = *boundaries.last().unwrap();
        let count: usize = lines[i][29..32].trim().parse().unwrap();
        events += usize::from(&lines[i][28..29] == "4");
        boundaries.push(i + 1 + count);
    }
    assert_eq!(events, 3);
    assert_eq!(boundaries.len() - 1, 120 + 3);
    assert_eq!(*boundaries.last().unwrap(), lines.len());
    for n in 1..=lines.len() {
        match parse_obs(&lines[..n].join("\n"), "cut.05o") {
            Ok(f) => {
                assert!(boundaries.contains(&n), "cut at line {n} parsed");
                let before = boundaries.iter().filter(|&&b| b < n).count();
                assert!(f.epochs.len() <= before && f.epochs.len() + 3 >= before);
            }
            Err(e) => {
                assert!(!boundaries.contains(&n), "cut at line {n}: {e}");
                assert_eq!(e.line, n, "{e}");
                assert!(e.message.contains("truncated"), "{e}");
            }
        }
    }
    let nav = nav_text();
    let lines: Vec<&str> = nav.lines().collect();
    for n in 1..=lines.len() {
        match parse_nav(&lines[..n].join("\n"), "cut.05n") {
            Ok(f) => {
                assert!(n >= 12 && (n - 12) % 8 == 0, "cut at line {n} parsed");
                assert_eq!(f.ephemerides.len(), (n - 12) / 8);
            }
            Err(e) => {
                assert_eq!(e.line, n, "{e}");
                assert!(e.message.contains("truncated"), "{e}");
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// Files as archives distribute them: CRINEX 1.0 and 3.0 made by RNX2CRX 4.1.0 (an
// independent implementation, PyPI `hatanaka` 2.8.1), gzip and Unix compress, and RINEX 4
// navigation (see data/gnss/rtklib-0759/README.md, "Derived fixtures").

fn bytes(name: &str) -> Vec<u8> {
    std::fs::read(data(name)).unwrap()
}

fn gzip(data: &[u8]) -> Vec<u8> {
    use std::io::Write;
    let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    e.write_all(data).unwrap();
    e.finish().unwrap()
}

#[test]
fn crinex_1_decodes_to_the_text_crx2rnx_gives() {
    use estimator_models::gnss::compressed::{decode, Layer};
    // CRX2RNX turns 07590920.05d back into the original file byte for byte (checked when the
    // fixture was made), so ours must give that text too.
    let d = decode(&bytes("07590920.05d"), "07590920.05d").unwrap();
    assert_eq!(d.layers, vec![Layer::Crinex(1)]);
    let plain = obs_text();
    let (ours, theirs): (Vec<&str>, Vec<&str>) =
        (d.text.lines().collect(), plain.lines().collect());
    assert_eq!(ours.len(), theirs.len());
    for (k, (a, b)) in ours.iter().zip(&theirs).enumerate() {
        assert_eq!(a, b, "line {}", k + 1);
    }
    assert_eq!(
        read_obs(&data("07590920.05d")).unwrap(),
        read_obs(&data("07590920.05o")).unwrap()
    );
}

#[test]
fn crinex_3_of_the_rinex_3_rendering_gives_the_same_observations() {
    let v2 = read_obs(&data("07590920.05o")).unwrap();
    let v3 = read_obs(&data("07590920.05o.crx")).unwrap();
    assert_eq!(v3.header.version, 3.04);
    assert_eq!(
        v3.header.obs_types,
        vec![(System::Gps, strings(&["L1C", "C1C", "L2W", "C2W"]))]
    );
    assert_eq!(v3.epochs.len(), 120);
    let v3_code = |c: &str| match c {
        "L1" => "L1C",
        "C1" => "C1C",
        "L2" => "L2W",
        "P2" => "C2W",
        _ => unreachable!(),
    };
    let mut values = 0;
    for (a, b) in v2.epochs.iter().zip(&v3.epochs) {
        assert_eq!(
            (a.time, a.flag, a.receiver_clock_offset),
            (b.time, b.flag, b.receiver_clock_offset)
        );
        assert_eq!(a.observations.len(), b.observations.len());
        for (sa, sb) in a.observations.iter().zip(&b.observations) {
            assert_eq!(sa.sat, sb.sat);
            assert_eq!(sa.values.len(), sb.values.len());
            for (va, vb) in sa.values.iter().zip(&sb.values) {
                assert_eq!(v3_code(&va.code), vb.code);
                assert_eq!((va.value, va.lli, va.ssi), (vb.value, vb.lli, vb.ssi));
                values += 1;
            }
        }
    }
    assert!(values > 3000, "{values}");
}

#[test]
fn gzip_and_unix_compress_are_detected_from_the_content() {
    use estimator_models::gnss::compressed::{decode, Layer};
    use estimator_models::gnss::rinex::{parse_nav_bytes, parse_obs_bytes};
    let plain = read_obs(&data("07590920.05o")).unwrap();
    // gzip of the plain file and of the CRINEX file, under names that say nothing.
    let gz = gzip(&bytes("07590920.05o"));
    assert_eq!(parse_obs_bytes(&gz, "a.dat").unwrap(), plain);
    let crx_gz = gzip(&bytes("07590920.05d"));
    let d = decode(&crx_gz, "b.dat").unwrap();
    assert_eq!(d.layers, vec![Layer::Gzip, Layer::Crinex(1)]);
    assert_eq!(parse_obs_bytes(&crx_gz, "b.dat").unwrap(), plain);
    // Two gzip members one after the other are one file (as `cat a.gz b.gz` makes).
    let text = bytes("07590920.05o");
    let mut two = gzip(&text[..30000]);
    two.extend(gzip(&text[30000..]));
    assert_eq!(parse_obs_bytes(&two, "c.dat").unwrap(), plain);
    // Unix compress (PyPI ncompress 1.0.2) of the CRINEX file, and gzip over that.
    let z = bytes("07590920.05d.Z");
    assert_eq!(
        decode(&z, "d.Z").unwrap().layers,
        vec![Layer::UnixCompress, Layer::Crinex(1)]
    );
    assert_eq!(read_obs(&data("07590920.05d.Z")).unwrap(), plain);
    assert_eq!(parse_obs_bytes(&gzip(&z), "e.gz").unwrap(), plain);
    // Navigation files too.
    assert_eq!(
        parse_nav_bytes(&gzip(&bytes("07590920.05n")), "f.gz").unwrap(),
        read_nav(&data("07590920.05n")).unwrap()
    );
}

#[test]
fn truncated_and_corrupt_compressed_files_are_located_errors() {
    use estimator_models::gnss::rinex::parse_obs_bytes;
    let gz = gzip(&bytes("07590920.05o"));
    for cut in [5, 11, gz.len() / 2, gz.len() - 4] {
        let e = parse_obs_bytes(&gz[..cut], "cut.gz").unwrap_err();
        assert_eq!(e.file, "cut.gz");
        assert!(e.message.contains("gzip data ends early"), "{cut}: {e}");
        assert!(e.message.contains(&format!("of {cut}")), "{cut}: {e}");
    }
    let mut bad = gz.clone();
    bad[gz.len() / 2] ^= 0x55;
    bad[gz.len() / 2 + 1] ^= 0xaa;
    let e = parse_obs_bytes(&bad, "bad.gz").unwrap_err();
    assert!(e.message.starts_with("gzip data"), "{e}");
    // compress(1) data has no length or check: a cut decodes to a prefix of the text, which
    // the reader reports as truncated, or which happens to end between two epochs and holds
    // the first epochs. Never a panic.
    let z = bytes("07590920.05d.Z");
    let plain = read_obs(&data("07590920.05o")).unwrap();
    let mut errors = 0;
    for cut in (0..z.len()).step_by(97) {
        match parse_obs_bytes(&z[..cut.max(2)], "cut.Z") {
            Err(e) => {
                assert_eq!(e.file, "cut.Z");
                errors += 1;
            }
            Ok(f) => assert_eq!(f.epochs[..], plain.epochs[..f.epochs.len()]),
        }
    }
    assert!(errors > 100, "{errors}");
    let mut bad = z.clone();
    for k in (100..bad.len()).step_by(50) {
        bad[k] = bad[k].wrapping_mul(31).wrapping_add(7);
    }
    assert!(parse_obs_bytes(&bad, "bad.Z").is_err());
}

#[test]
fn corrupt_crinex_names_the_line_of_the_compressed_file() {
    use estimator_models::gnss::rinex::parse_obs_bytes;
    let crx = String::from_utf8(bytes("07590920.05d")).unwrap();
    let lines: Vec<&str> = crx.lines().collect();
    let with = |k: usize, line: &str| {
        let mut l = lines.clone();
        l[k - 1] = line;
        l.join("\n") + "\n"
    };
    // Line 20 is the first epoch line, 21 its (empty) clock line, 22 and 23 the data of G 3
    // and G 7. A bad digit in G 7's second field is reported there, at the field's column.
    assert!(lines[19].starts_with("&05  4  2"), "{}", lines[19]);
    assert!(
        lines[22].starts_with("3&-691177898 3&24361933475"),
        "{}",
        lines[22]
    );
    let bad = lines[22].replacen("3&24361933475", "3&2436x933475", 1);
    let e = parse_obs_bytes(with(23, &bad).as_bytes(), "bad.05d").unwrap_err();
    assert_eq!((e.line, e.column), (23, Some(14)), "{e}");
    assert!(e.message.contains("G 7 observation 2"), "{e}");
    // A difference where the arc has no start.
    let bad = lines[22].replacen("3&-691177898", "-691177898", 1);
    let e = parse_obs_bytes(with(23, &bad).as_bytes(), "bad.05d").unwrap_err();
    assert_eq!((e.line, e.column), (23, Some(1)), "{e}");
    assert!(e.message.contains("without the start of its arc"), "{e}");
    // A month 13 in the first epoch line: found by the RINEX reader in the rebuilt text and
    // reported on the CRINEX line it came from (20), with the rebuilt line (18) and column.
    let bad = lines[19].replacen("&05  4", "&05 13", 1);
    let e = parse_obs_bytes(with(20, &bad).as_bytes(), "bad.05d").unwrap_err();
    assert_eq!((e.line, e.column), (20, None), "{e}");
    assert!(
        e.message.contains("decompressed RINEX line 18, column 4"),
        "{e}"
    );
    // A header line is a copy: its line and column are the CRINEX file's.
    let k = lines
        .iter()
        .position(|l| l.contains("APPROX POSITION XYZ"))
        .unwrap();
    let bad = lines[k].replacen("-3976219.5082", "-39762x9.5082", 1);
    let e = parse_obs_bytes(with(k + 1, &bad).as_bytes(), "bad.05d").unwrap_err();
    assert_eq!((e.line, e.column), (k + 1, Some(1)), "{e}");
    // Every truncation: an error naming a line, never a panic.
    for n in (0..lines.len()).step_by(7) {
        let text = lines[..n].join("\n");
        if let Err(e) = parse_obs_bytes(text.as_bytes(), "cut.05d") {
            assert!(e.line <= n.max(1), "{e}");
        }
    }
}

#[test]
fn rinex_4_navigation_gives_the_rinex_2_ephemerides_and_klobuchar() {
    let v2 = read_nav(&data("07590920.05n")).unwrap();
    let v4 = read_nav(&data("07590920.rnx4n")).unwrap();
    assert_eq!(v4.header.version, 4.0);
    assert_eq!(v4.header.leap_seconds, Some(13));
    assert_eq!(v4.header.iono_alpha, v2.header.iono_alpha);
    assert_eq!(v4.header.iono_beta, v2.header.iono_beta);
    assert_eq!(v4.ephemerides.len(), v2.ephemerides.len());
    assert_eq!(v4.ephemerides, v2.ephemerides);
}

#[test]
fn rinex_4_navigation_skips_other_records_and_locates_errors() {
    let base = std::fs::read_to_string(data("07590920.rnx4n")).unwrap();
    let first_eph = base.find("> EPH").unwrap();
    let (head, body) = base.split_at(first_eph);
    // A Galileo INAV record (8 lines), a GLONASS FDMA one (5 lines), STO and EOP records.
    let others = "> EPH E11 INAV
E11 2005 04 02 02 00 00 1.0D-04 1.0D-12 0.0D+00
     1.0D+00 1.0D+00 1.0D+00 1.0D+00
     1.0D+00 1.0D-03 1.0D+00 5.4D+03
     1.0D+00 1.0D+00 1.0D+00 1.0D+00
     1.0D+00 1.0D+00 1.0D+00 1.0D+00
     1.0D+00 1.0D+00 1.0D+00 1.0D+00
     1.0D+00 1.0D+00 1.0D+00 1.0D+00
     1.0D+00 1.0D+00 1.0D+00 1.0D+00
> EPH R05 FDMA
R05 2005 04 02 02 00 00 1.0D-04 1.0D-12 0.0D+00
     1.0D+00 1.0D+00 1.0D+00 1.0D+00
     1.0D+00 1.0D+00 1.0D+00 1.0D+00
     1.0D+00 1.0D+00 1.0D+00 1.0D+00
     1.0D+00 1.0D+00 1.0D+00 1.0D+00
> STO G01 LNAV
    2005 04 02 02 00 00 GPUT
     5.184000000000D+05-2.793967723850D-09-5.329070518200D-15 0.000000000000D+00
> EOP G01 CNVX
    2005 04 02 02 00 00 0.0D+00 0.0D+00 0.0D+00
     0.0D+00 0.0D+00 0.0D+00
     0.0D+00 0.0D+00 0.0D+00 0.0D+00
";
    let text = format!("{head}{others}{body}");
    let nav = parse_nav(&text, "mixed.rnx").unwrap();
    assert_eq!(
        nav.ephemerides,
        read_nav(&data("07590920.05n")).unwrap().ephemerides
    );
    // Without the ION record there is no Klobuchar model (the CLI warns).
    let no_ion: String = {
        let at = head.find("> ION").unwrap();
        format!("{}{}", &head[..at], body)
    };
    let nav = parse_nav(&no_ion, "no-ion.rnx").unwrap();
    assert_eq!((nav.header.iono_alpha, nav.header.iono_beta), (None, None));
    // A GPS LNAV record one line short, an unknown record type, a bad number.
    let before = head.lines().count() + others.lines().count();
    let short = text.replacen("     5.195760000000D+05\n> EPH G", "> EPH G", 1);
    assert_ne!(short, text);
    let e = parse_nav(&short, "short.rnx").unwrap_err();
    assert!(
        e.message.contains("7 lines after this one, 8 expected"),
        "{e}"
    );
    assert_eq!(e.line, before + 1, "{e}");
    let e = parse_nav(&text.replacen("> STO", "> XYZ", 1), "x.rnx").unwrap_err();
    assert_eq!(e.column, Some(3), "{e}");
    assert!(e.message.contains("unknown record type"), "{e}");
    let e = parse_nav(
        &text.replacen("1.118000000000D-08", "1.118000000x00D-08", 1),
        "x.rnx",
    )
    .unwrap_err();
    assert_eq!((e.line, e.column), (6, Some(24)), "{e}");
}

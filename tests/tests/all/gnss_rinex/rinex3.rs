//! RINEX 3 rendering of the first two epochs, by hand from the v2 values (RINEX 3.04: an
//! epoch line `> yyyy mm dd hh mm ss.sssssss  f nnn`, then one line per satellite: the
//! satellite `Gnn` and the observations in the F14.3 I1 I1 layout of RINEX 2). The v2 codes
//! map to L1C C1C L2W C2W (C/A on L1, semi-codeless P(Y) on L2). A GLONASS satellite with 14
//! observation types (a continuation line in the header) is added in the second epoch.
//!
//! RINEX 3 navigation: GPS records read, other systems skipped by their length.

use estimator_models::gnss::rinex::{parse_nav, parse_obs, read_obs, System};
use estimator_models::gnss::time::GpsTime;

use super::support::{data, gps, hl, strings};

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

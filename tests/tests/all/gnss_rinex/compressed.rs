//! Files as archives distribute them: CRINEX 1.0 and 3.0 made by RNX2CRX 4.1.0 (an
//! independent implementation, PyPI `hatanaka` 2.8.1), gzip and Unix compress, and RINEX 4
//! navigation (see data/gnss/rtklib-0759/README.md, "Derived fixtures").

use estimator_models::gnss::rinex::{parse_nav, read_nav, read_obs, System};

use super::support::{data, obs_text, strings};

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

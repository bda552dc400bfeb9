//! Errors: file, 1-based line and column.

use estimator_models::gnss::rinex::{parse_nav, parse_obs, read_nav, RinexError};

use super::support::{nav_text, obs_text};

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

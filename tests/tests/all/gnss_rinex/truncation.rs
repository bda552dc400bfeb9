//! Fuzz-ish: truncations and corruptions of the real files never panic.

use estimator_models::gnss::rinex::{parse_nav, parse_obs, ObsFile};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

use super::support::{nav_text, obs_text};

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

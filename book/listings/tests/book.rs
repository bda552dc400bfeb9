//! The book as a reader gets it, checked on the **built HTML**: it builds with mdbook and
//! mdbook-katex without a warning; every chapter page has the course's sections as real
//! headings; no code block swallowed prose or math that should have been rendered; no page loads
//! anything from the network (no playground either) and the prose links only to the listed
//! outside pages; every internal link, anchor and image resolves; the listings are included from
//! the code (not copied). In headless Chromium: every display equation fits a phone's and a
//! desktop's width but for wide matrices, which scroll visibly, and no page requests anything
//! from outside the book once its scripts have run. On the Markdown: every chapter is in the
//! summary.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use scraper::{ElementRef, Html, Selector};

/// The pinned versions (.ci/run installs them).
const MDBOOK: &str = "0.5.3";
const MDBOOK_KATEX: &str = "0.10.0";

/// The sections every chapter has, in this order (other sections may stand between them).
const SHAPE: [&str; 8] = [
    "Intuition",
    "The math",
    "The code",
    "Its output",
    "Exercises",
    "Solutions",
    "Pitfalls",
    "Summary",
];

/// The outside pages the prose links to, each allowed here by name. A link to any other
/// outside page fails the check, and so does an entry here that no page links to any more.
const EXTERNAL_LINKS: &[&str] = &[];

/// Code blocks that show markup on purpose, as (page, a string of the block): the LaTeX that
/// `estimator explain --latex` and `--json` print is program output, not math left unrendered.
/// (print.html holds every chapter again.) An entry that no block matches fails the check.
const MARKUP_ON_PURPOSE: &[(&str, &str)] = &[
    ("cli.html", "$ estimator explain crane --latex"),
    ("cli.html", "$ estimator explain crane-stationary --json"),
    ("print.html", "$ estimator explain crane --latex"),
    ("print.html", "$ estimator explain crane-stationary --json"),
];

/// The workspace root (this crate is book/listings).
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// One page of the built book.
struct Page {
    /// Its path relative to the book's root, with `/` separators.
    name: String,
    /// Its file.
    path: PathBuf,
    /// The parsed document.
    html: Html,
    /// Its text.
    source: String,
}

/// The built book: where it is and its pages.
struct Book {
    out: PathBuf,
    pages: Vec<Page>,
}

// `Html` holds `Cell`s (tendril's reference counts), so a page is not `Sync`; each test parses
// the pages it needs from the one build instead of sharing parsed documents.
static BUILT: OnceLock<PathBuf> = OnceLock::new();

/// Builds the book once per test run (into Cargo's temporary directory for this package),
/// failing on any error or warning, and returns the output directory.
fn built() -> &'static Path {
    BUILT.get_or_init(|| {
        let book = root().join("book");
        let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("book");
        let _ = std::fs::remove_dir_all(&out);
        let run = Command::new("mdbook")
            .arg("build")
            .arg(&book)
            .arg("--dest-dir")
            .arg(&out)
            .output();
        let run = match run {
            Ok(r) => r,
            Err(e) => panic!(
                "mdbook could not be run ({e}): install it with `cargo install mdbook --locked --version {MDBOOK}` and \
                 `cargo install mdbook-katex --locked --version {MDBOOK_KATEX}` (.ci/run does)"
            ),
        };
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(run.status.success(), "mdbook build failed:\n{stderr}");
        // mdbook reports a missing include, a KaTeX parse error or a bad link as ERROR or WARN
        // and still exits 0: any such line fails the build here.
        for line in stderr.lines() {
            assert!(
                !line.contains("WARN") && !line.contains("ERROR"),
                "mdbook reported a problem:\n{stderr}"
            );
        }
        out
    })
}

/// The built book with every HTML page parsed.
fn book() -> Book {
    let out = built().to_path_buf();
    let mut pages = Vec::new();
    let mut dirs = vec![out.clone()];
    while let Some(dir) = dirs.pop() {
        for entry in std::fs::read_dir(&dir).expect("the output can be read") {
            let path = entry.expect("an entry").path();
            if path.is_dir() {
                dirs.push(path);
            } else if path.extension().is_some_and(|e| e == "html") {
                let source = std::fs::read_to_string(&path).expect("a page can be read");
                let name = path
                    .strip_prefix(&out)
                    .unwrap_or(&path)
                    .to_string_lossy()
                    .replace('\\', "/");
                pages.push(Page {
                    name,
                    html: Html::parse_document(&source),
                    path,
                    source,
                });
            }
        }
    }
    pages.sort_by(|a, b| a.name.cmp(&b.name));
    assert!(pages.len() > 3, "the book has pages");
    Book { out, pages }
}

fn select(css: &str) -> Selector {
    Selector::parse(css).unwrap_or_else(|e| panic!("selector {css}: {e:?}"))
}

/// The text of an element, whitespace collapsed.
fn text(e: ElementRef) -> String {
    e.text()
        .collect::<String>()
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}

/// An address that leaves the book: a scheme or a protocol-relative `//host`.
fn is_external(url: &str) -> bool {
    url.starts_with("//")
        || url.split_once(':').is_some_and(|(scheme, _)| {
            !scheme.is_empty()
                && scheme
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '+')
        })
}

/// The chapters of SUMMARY.md, in order, as paths relative to book/src.
fn chapters() -> Vec<String> {
    let summary = std::fs::read_to_string(root().join("book/src/SUMMARY.md")).expect("SUMMARY.md");
    summary
        .lines()
        .filter_map(|l| {
            let start = l.find("](")? + 2;
            let end = l[start..].find(')')? + start;
            Some(l[start..end].to_string())
        })
        .collect()
}

/// The built page of a chapter's Markdown file.
fn page_of(chapter: &str) -> String {
    chapter.replace(".md", ".html")
}

#[test]
fn every_chapter_page_has_the_course_sections_as_real_headings() {
    let book = book();
    let h2 = select("main h2");
    let mut problems = Vec::new();
    for chapter in chapters().iter().filter(|c| *c != "introduction.md") {
        let name = page_of(chapter);
        let Some(page) = book.pages.iter().find(|p| p.name == name) else {
            problems.push(format!("{name}: not built"));
            continue;
        };
        let headings: Vec<String> = page.html.select(&h2).map(text).collect();
        let mut at = 0;
        for want in SHAPE {
            match headings[at..].iter().position(|h| h == want) {
                Some(i) => at += i + 1,
                None => {
                    problems.push(format!(
                        "{name}: no <h2>{want}</h2> after the sections before it (the page's \
                         sections: {headings:?})"
                    ));
                    break;
                }
            }
        }
    }
    assert!(
        problems.is_empty(),
        "chapter pages without their sections:\n{}",
        problems.join("\n")
    );
}

/// What marks a code block that holds what should have been rendered: math source, Markdown
/// emphasis or headings, rendered KaTeX.
fn unrendered_markup(code: &str) -> Option<&'static str> {
    const MARKERS: [(&str, &str); 7] = [
        ("$$", "display math source ($$)"),
        ("\\frac", "math source (\\frac)"),
        ("\\operatorname", "math source (\\operatorname)"),
        ("\\begin{", "math source (\\begin{…})"),
        ("class=\"katex", "rendered KaTeX"),
        ("**", "Markdown emphasis (**)"),
        ("\n## ", "a Markdown heading"),
    ];
    let code = format!("\n{code}");
    MARKERS
        .iter()
        .find(|(m, _)| code.contains(m))
        .map(|(_, what)| *what)
}

#[test]
fn no_code_block_holds_prose_or_math_that_should_have_been_rendered() {
    let book = book();
    let blocks = select("main pre");
    let mut used = BTreeSet::new();
    let mut problems = Vec::new();
    for page in &book.pages {
        for block in page.html.select(&blocks) {
            // The text as the reader sees it (entities decoded), and the inner HTML, where
            // rendered KaTeX would show as markup.
            let seen: String = block.text().collect();
            let inner = block.inner_html();
            let Some(what) = unrendered_markup(&seen)
                .or_else(|| inner.contains("class=\"katex").then_some("rendered KaTeX"))
            else {
                continue;
            };
            if let Some(allowed) = MARKUP_ON_PURPOSE
                .iter()
                .find(|(p, s)| *p == page.name && seen.contains(s))
            {
                used.insert(*allowed);
                continue;
            }
            let first = seen.lines().find(|l| !l.trim().is_empty()).unwrap_or("");
            problems.push(format!(
                "{}: a code block holds {what}; it starts `{}`",
                page.name,
                first.trim()
            ));
        }
        // Everything was expanded and rendered: no include left, no math left as source
        // outside the code.
        if page.source.contains("{{#") {
            problems.push(format!(
                "{}: an mdbook include was left unexpanded",
                page.name
            ));
        }
        let main = select("main");
        let mut prose = String::new();
        for m in page.html.select(&main) {
            for node in m.descendants() {
                if let Some(t) = node.value().as_text() {
                    let in_code = node.ancestors().any(|a| {
                        a.value()
                            .as_element()
                            .is_some_and(|e| e.name() == "code" || e.name() == "pre")
                    });
                    if !in_code {
                        prose.push_str(t);
                    }
                }
            }
        }
        if prose.contains("$$") {
            problems.push(format!(
                "{}: display math was left unrendered ($$)",
                page.name
            ));
        }
    }
    for allowed in MARKUP_ON_PURPOSE {
        if !used.contains(allowed) {
            problems.push(format!(
                "MARKUP_ON_PURPOSE lists {allowed:?}, which no code block shows any more"
            ));
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn nothing_on_any_page_loads_from_the_network_and_the_prose_links_only_to_listed_pages() {
    let book = book();
    let sources = select("[src]");
    let links = select("link[href]");
    let scripts = select("script");
    let playground = select(".playground, pre.playground, code.playground");
    let anchors = select("main a[href]");
    let mut problems = Vec::new();
    let mut external = BTreeSet::new();
    for page in &book.pages {
        // Nothing the page itself loads (scripts, stylesheets, icons, images, fonts, frames)
        // comes from the network: the book works offline.
        for e in page.html.select(&sources) {
            let src = e.value().attr("src").unwrap_or("");
            if is_external(src) && !src.starts_with("data:") {
                problems.push(format!("{}: <{}> loads {src}", page.name, e.value().name()));
            }
        }
        for e in page.html.select(&links) {
            let href = e.value().attr("href").unwrap_or("");
            if is_external(href) {
                problems.push(format!("{}: <link> loads {href}", page.name));
            }
        }
        // Inline scripts fetch nothing from outside.
        for e in page.html.select(&scripts) {
            let code: String = e.text().collect();
            if code.contains("http://") || code.contains("https://") {
                problems.push(format!(
                    "{}: an inline script names an outside address: {}",
                    page.name,
                    code.trim()
                ));
            }
        }
        // mdbook's book.js asks the Rust playground for its crate list as soon as a page has
        // a runnable block: `[output.html.playground] runnable = false` in book.toml leaves
        // none.
        if page.html.select(&playground).next().is_some() {
            problems.push(format!(
                "{}: a runnable playground block (the page would ask play.rust-lang.org)",
                page.name
            ));
        }
        for a in page.html.select(&anchors) {
            let href = a.value().attr("href").unwrap_or("");
            if is_external(href) && !href.starts_with("mailto:") {
                external.insert(href.to_string());
                if !EXTERNAL_LINKS.contains(&href) {
                    problems.push(format!(
                        "{}: links to {href}, which EXTERNAL_LINKS does not list",
                        page.name
                    ));
                }
            }
        }
    }
    for listed in EXTERNAL_LINKS {
        if !external.contains(*listed) {
            problems.push(format!(
                "EXTERNAL_LINKS lists {listed}, which no page links to any more"
            ));
        }
    }
    assert!(
        problems.is_empty(),
        "the built book reaches outside:\n{}",
        problems.join("\n")
    );
}

#[test]
fn every_internal_link_anchor_and_image_resolves() {
    let book = book();
    let refs = select("[href], [src]");
    // The ids of each page, by its canonical path (a link's target is canonicalised to match).
    let mut ids: std::collections::HashMap<PathBuf, BTreeSet<String>> = Default::default();
    let id = select("[id]");
    for page in &book.pages {
        ids.insert(
            page.path
                .canonicalize()
                .unwrap_or_else(|_| page.path.clone()),
            page.html
                .select(&id)
                .filter_map(|e| e.value().attr("id").map(str::to_string))
                .collect(),
        );
    }
    let mut broken = Vec::new();
    let mut checked = 0;
    for page in &book.pages {
        // 404.html is served from the site root and uses absolute paths.
        if page.name == "404.html" {
            continue;
        }
        for e in page.html.select(&refs) {
            for url in ["href", "src"].iter().filter_map(|a| e.value().attr(a)) {
                if is_external(url) || url.starts_with('#') && url.len() == 1 {
                    continue;
                }
                let url = url.replace("%20", " ");
                let (file, fragment) = match url.split_once('#') {
                    Some((f, frag)) => (f, Some(frag)),
                    None => (url.as_str(), None),
                };
                let file = file.split('?').next().unwrap_or(file);
                let target = if file.is_empty() {
                    page.path.clone()
                } else {
                    page.path.parent().unwrap_or(&book.out).join(file)
                };
                let target = if target.is_dir() {
                    target.join("index.html")
                } else {
                    target
                };
                checked += 1;
                if !target.is_file() {
                    broken.push(format!(
                        "{}: links to {url}, which is not in the book",
                        page.name
                    ));
                    continue;
                }
                if let Some(fragment) = fragment.filter(|f| !f.is_empty()) {
                    let target = target.canonicalize().unwrap_or(target);
                    let found = ids.get(&target).is_some_and(|ids| ids.contains(fragment));
                    if !found {
                        broken.push(format!(
                            "{}: links to {url}, whose anchor #{fragment} is not on that page",
                            page.name
                        ));
                    }
                }
            }
        }
    }
    assert!(checked > 1000, "only {checked} links and images were found");
    assert!(
        broken.is_empty(),
        "broken links and images:\n{}",
        broken.join("\n")
    );
}

#[test]
fn every_chapter_is_in_the_summary() {
    let chapters = chapters();
    let listed: BTreeSet<&str> = chapters.iter().map(String::as_str).collect();
    let src = root().join("book/src");
    let mut problems = Vec::new();
    for entry in std::fs::read_dir(&src).expect("book/src") {
        let name = entry
            .expect("an entry")
            .file_name()
            .to_string_lossy()
            .to_string();
        if name.ends_with(".md") && name != "SUMMARY.md" && !listed.contains(name.as_str()) {
            problems.push(format!("book/src/{name} is not in SUMMARY.md"));
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn the_crane_and_model_language_chapters_include_the_code() {
    let out = built();
    let page = std::fs::read_to_string(out.join("model-language.html")).expect("the page is built");
    // The crane listing comes from models/src/crane.rs through an anchor.
    assert!(
        page.contains("pub mod crane"),
        "the crane listing was not included"
    );
    assert!(
        page.contains("fn step"),
        "the crane listing was not included"
    );
    // The crane chapter: the Jacobians generated from the models' symbolic output
    // (book/src/generated, kept current by tests/tests/all/book_generated.rs), the code by anchor.
    let crane = std::fs::read_to_string(out.join("kalman-crane.html"))
        .expect("the Kalman filter chapter is built");
    // The math is rendered at build time: the four F's are KaTeX display blocks, and no LaTeX
    // source is left on the page.
    assert!(
        crane.matches("class=\"katex-display\"").count() >= 9,
        "the generated Jacobians were not rendered"
    );
    assert!(
        !crane.contains("\\begin{bmatrix}"),
        "a matrix was left as LaTeX source"
    );
    for listing in [
        "pub mod stationary",
        "pub mod constant_velocity",
        "pub mod four_state",
        "f.predict(&amp;crane::Input",
        "fn stationary_crane_reproduces_the_running_mean",
    ] {
        assert!(
            crane.contains(listing),
            "the listing with `{listing}` was not included"
        );
    }
    assert!(
        crane.contains("Steps with every error inside its 3σ bound"),
        "the example's output was not included"
    );
}

/// The widths the display math is measured at: a phone's screen (390 px, the iPhone 12 to 15)
/// and a desktop's window (1280 px: the sidebar and the book's 920 px column side by side).
const WIDTHS: [u32; 2] = [390, 1280];

/// The line the probe writes when it has measured every page.
const PROBE_DONE: &str = "PROBE-DONE";

/// The page that loads each of `pages` (addresses relative to the probe) in an iframe, at each
/// of `widths`, one after the other, and writes a line per page (`PAGE|width|page|displays`),
/// one per display that is wider than its block or does not scroll visibly (`WIDE|…`), one per
/// request the page made to an address outside the book (`NET|width|page|url`, from the
/// page's resource timing, after its scripts ran), then [`PROBE_DONE`].
fn probe_page(pages: &[String], widths: &[u32]) -> String {
    let list = |v: Vec<String>| v.join(",");
    let pages = list(pages.iter().map(|p| format!("\"{p}\"")).collect());
    let widths = list(widths.iter().map(u32::to_string).collect());
    format!(
        r#"<!doctype html><html><body><iframe id="f" style="height:900px;border:0"></iframe>
<pre id="out"></pre>
<script>
const pages = [{pages}], widths = [{widths}];
const f = document.getElementById('f'), out = [];
let i = 0;
function next() {{
  if (i >= pages.length * widths.length) {{
    document.getElementById('out').textContent = out.join('\n') + '\n{PROBE_DONE}';
    return;
  }}
  f.style.width = widths[Math.floor(i / pages.length)] + 'px';
  f.src = pages[i % pages.length];
}}
f.addEventListener('load', () => setTimeout(() => {{
  const d = f.contentDocument, w = widths[Math.floor(i / pages.length)], p = pages[i % pages.length];
  const all = d.querySelectorAll('.katex-display');
  out.push(['PAGE', w, p, all.length].join('|'));
  all.forEach((e, k) => {{
    const style = getComputedStyle(e);
    // A matrix is a table between delimiters (bmatrix, pmatrix: KaTeX's \left[ … \right]);
    // aligned or gathered rows are not.
    const matrix = Math.max(0, ...Array.from(e.querySelectorAll('.mtable'))
      .filter(m => {{ const i = m.closest('.minner'); return i && i.querySelector(':scope > .mopen'); }})
      .map(m => Math.round(m.getBoundingClientRect().width)));
    const visible = style.overflowX === 'auto' && style.backgroundImage.includes('radial-gradient');
    if (e.scrollWidth > e.clientWidth + 1 || !visible) {{
      out.push(['WIDE', w, p, k, e.clientWidth, e.scrollWidth, matrix, visible,
        e.textContent.replace(/\s+/g, ' ').slice(0, 80)].join('|'));
    }}
  }});
  // Requests outside the book (a playground's crate list, a CDN): virtual time waits for a
  // pending fetch, so a request the page's scripts made on load is listed by now.
  f.contentWindow.performance.getEntriesByType('resource')
    .map(r => r.name)
    .filter(n => !n.startsWith('file:') && !n.startsWith('data:') && !n.startsWith('blob:'))
    .forEach(n => out.push(['NET', w, p, n].join('|')));
  i += 1;
  next();
}}, 100));
next();
</script></body></html>"#
    )
}

/// Runs headless Chromium on `url` and returns the DOM after its scripts ran and what Chromium
/// wrote to stderr, or panics with how to install Chromium.
fn chromium_dump(url: &str) -> (String, String) {
    let chromium = std::env::var("CHROMIUM").unwrap_or_else(|_| "chromium".into());
    let tmp = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let profile = tmp.join("chromium-profile");
    let _ = std::fs::remove_dir_all(&profile);
    // The DOM and the log go to files, not pipes: a pipe nobody reads while Chromium runs
    // would stall it once full.
    let (dom, log) = (
        tmp.join("chromium-dom.html"),
        tmp.join("chromium-stderr.txt"),
    );
    let file = |p: &Path| std::fs::File::create(p).expect("a file for Chromium's output");
    let child = Command::new(&chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--allow-file-access-from-files",
            "--virtual-time-budget=120000",
            "--dump-dom",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(url)
        .stdout(file(&dom))
        .stderr(file(&log))
        .spawn();
    let mut child = match child {
        Ok(c) => c,
        Err(e) => panic!(
            "{chromium} could not be run ({e}): the book's layout is measured in headless Chromium; \
             install it with `apt-get install chromium` (.ci/run does) or name it in $CHROMIUM"
        ),
    };
    // Chromium stops by itself once the page is done; a hung one is stopped after 5 minutes.
    let start = std::time::Instant::now();
    while child.try_wait().ok().flatten().is_none() {
        if start.elapsed() > std::time::Duration::from_secs(300) {
            let _ = child.kill();
            panic!("Chromium did not finish measuring the book in 5 minutes");
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    let read =
        |p: &Path| String::from_utf8_lossy(&std::fs::read(p).unwrap_or_default()).into_owned();
    (read(&dom), read(&log))
}

#[test]
fn in_a_browser_the_math_fits_a_phone_and_a_desktop_and_no_page_requests_the_network() {
    let out = built();
    // Every page a reader opens: the chapters, the introduction (index.html) and print.html.
    let mut pages: Vec<String> = chapters().iter().map(|c| page_of(c)).collect();
    pages.extend(["index.html".to_string(), "print.html".to_string()]);
    // The probe stands beside the book, not in it, so the other tests never see it as a page.
    let book_dir = out
        .file_name()
        .expect("the book's directory")
        .to_string_lossy();
    let addresses: Vec<String> = pages.iter().map(|p| format!("{book_dir}/{p}")).collect();
    let probe = out.with_file_name("layout-probe.html");
    std::fs::write(&probe, probe_page(&addresses, &WIDTHS)).expect("the probe is written");
    let (dom, log) = chromium_dump(&format!("file://{}", probe.display()));
    let text = dom
        .split("<pre id=\"out\">")
        .nth(1)
        .and_then(|t| {
            t.split(PROBE_DONE)
                .next()
                .filter(|_| t.contains(PROBE_DONE))
        })
        .unwrap_or_else(|| {
            panic!("the probe did not finish; Chromium gave:\n{dom}\nand wrote:\n{log}")
        });
    let text = text
        .replace("&amp;", "&")
        .replace("&lt;", "<")
        .replace("&gt;", ">");
    let mut measured = 0;
    let mut displays = 0;
    let mut phone_scrolling = 0;
    let mut problems = Vec::new();
    for line in text.lines().filter(|l| !l.is_empty()) {
        let f: Vec<&str> = line.split('|').collect();
        match f.as_slice() {
            ["NET", w, page, url] => problems.push(format!(
                "{page} at {w} px: requested {url}, outside the book"
            )),
            ["PAGE", _, _, n] => {
                measured += 1;
                displays += n.parse::<usize>().expect("a count");
            }
            ["WIDE", w, page, k, client, scroll, matrix, visible, what @ ..] => {
                let (client, scroll, matrix): (u32, u32, u32) = (
                    client.parse().expect("px"),
                    scroll.parse().expect("px"),
                    matrix.parse().expect("px"),
                );
                if *visible != "true" {
                    problems.push(format!(
                        "{page} at {w} px: display {k} does not scroll visibly (overflow-x auto \
                         and its edge shadows)"
                    ));
                }
                if scroll > client + 1 {
                    // A matrix at least half the column wide may scroll; any other line fits.
                    if 2 * matrix >= client {
                        if *w == WIDTHS[0].to_string() {
                            phone_scrolling += 1;
                        }
                    } else {
                        problems.push(format!(
                            "{page} at {w} px: display {k} is {scroll} px wide in a {client} px \
                             column: {}",
                            what.join("|")
                        ));
                    }
                }
            }
            _ => panic!("the probe wrote an unexpected line: {line}"),
        }
    }
    assert_eq!(
        measured,
        pages.len() * WIDTHS.len(),
        "not every page was measured:\n{text}"
    );
    assert!(
        displays > 200 * WIDTHS.len(),
        "only {displays} displays were found"
    );
    assert!(
        phone_scrolling > 0,
        "no wide matrix scrolls at a phone's width: the check measured nothing wide"
    );
    assert!(
        problems.is_empty(),
        "display math that does not fit (break it into rows) or cannot be scrolled, or a \
         request to the network:\n{}",
        problems.join("\n")
    );
}

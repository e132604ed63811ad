//! The bad-input corpus (lumol-style): every file in `tests/bad-input/` holds campaign
//! documents separated by lines `+++`; each document ends with a line `#^ MESSAGE`, a part of
//! the error the campaign parser must give for it (file, line, key, value and allowed range).
//! Comment lines at the top of a document are not part of it, so its line numbers count from
//! its first non-comment line. Add a case by adding a document; no code changes.

use granfluid::campaign::Campaign;
use std::path::Path;

/// (file, document number, document text, expected message) for every case of the corpus.
fn cases() -> Vec<(String, usize, String, String)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad-input");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .expect("tests/bad-input exists")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    let mut out = Vec::new();
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        let name = f.file_name().unwrap().to_string_lossy().into_owned();
        for (k, doc) in text.split("\n+++\n").enumerate() {
            let lines: Vec<&str> = doc
                .lines()
                .skip_while(|l| l.starts_with('#') && !l.starts_with("#^"))
                .collect();
            let expected = lines
                .iter()
                .rev()
                .find_map(|l| l.strip_prefix("#^ "))
                .unwrap_or_else(|| panic!("{name} document {k}: no `#^ message` line"))
                .to_string();
            out.push((name.clone(), k, lines.join("\n") + "\n", expected));
        }
    }
    out
}

#[test]
fn every_bad_campaign_is_refused_with_its_message() {
    let cases = cases();
    assert!(cases.len() >= 30, "only {} cases found", cases.len());
    let mut failures = Vec::new();
    for (file, k, doc, expected) in &cases {
        match Campaign::from_toml(doc, "bad.toml") {
            Ok(_) => failures.push(format!("{file} #{k}: accepted, expected `{expected}`")),
            Err(e) => {
                // The message as the binary prints it: the error and its causes, joined by ": ".
                let mut msg = e.to_string();
                let mut cause = std::error::Error::source(&e);
                while let Some(c) = cause {
                    msg = format!("{msg}: {c}");
                    cause = c.source();
                }
                if !msg.contains(expected.as_str()) {
                    failures.push(format!("{file} #{k}: got `{msg}`, expected `{expected}`"));
                } else if msg.matches(expected.as_str()).count() > 1 {
                    failures.push(format!("{file} #{k}: `{expected}` repeated in `{msg}`"));
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} bad-input cases failed:\n  {}",
        failures.len(),
        cases.len(),
        failures.join("\n  ")
    );
}

/// The corpus' base document is valid: every failure above comes from the one bad line.
#[test]
fn the_corpus_base_document_is_accepted() {
    let ok = "name = \"bad\"\nseed = 1\nn = 500\nruns = 2\neta = [0.2]\neps = [0.9]\n\
              [phases]\nt_eq = 1.0\nt_relax = 1.0\nt_run = 10.0\n\
              [observe]\nobservables = [\"fqt\", \"msd\"]\nq = [1.0]\n";
    Campaign::from_toml(ok, "ok.toml").expect("the base document is valid");
}

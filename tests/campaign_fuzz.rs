//! A property test of the campaign parser (cargo-fuzz needs a nightly toolchain, which we do not
//! assume): any text gives a campaign or a typed error, never a panic. The inputs are the
//! repository's campaign files and the bad-input corpus, mutated by a seeded generator (values
//! replaced by extremes — NaN, ±inf, 0, negative, huge, empty, wrong types, Unicode —, lines
//! deleted or duplicated, bytes flipped, tables truncated), so the cases are the same on every
//! run and a failure names its seed and case.

use granfluid::campaign::Campaign;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;

const CASES: usize = 20000;

/// Values that stress the range checks and the type checks.
const EXTREMES: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "0",
    "-0.0",
    "-1",
    "1e308",
    "-1e308",
    "5e-324",
    "18446744073709551615",
    "9223372036854775807",
    "-9223372036854775808",
    "\"\"",
    "\"x\"",
    "[]",
    "[nan]",
    "[0.1, 0.1]",
    "[1e400]",
    "true",
    "{}",
    "[[]]",
    "\"🙂\"",
    "0.7399",
    "0.545",
    "1.0000001",
    "\"../x\"",
    "[0.1, \"a\"]",
    "1979-05-27",
];

fn corpus() -> Vec<String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut texts = Vec::new();
    for dir in ["campaigns", "tests/bad-input"] {
        let mut files: Vec<_> = std::fs::read_dir(root.join(dir))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect();
        files.sort();
        for f in files {
            let t = std::fs::read_to_string(&f).unwrap();
            // The paper's N = 200000 makes each parse build large q grids (seconds); the
            // parser's paths do not depend on N, so the base documents use N = 2000.
            let t = t
                .replace("n = 200000", "n = 2000")
                .replace("n = 10000", "n = 2000");
            texts.extend(t.split("\n+++\n").map(str::to_string));
        }
    }
    assert!(texts.len() >= 40, "corpus of {} documents", texts.len());
    texts
}

fn mutate(text: &str, rng: &mut ChaCha8Rng) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    for _ in 0..rng.random_range(1..4) {
        if lines.is_empty() {
            break;
        }
        let i = rng.random_range(0..lines.len());
        match rng.random_range(0..6) {
            // Replace the value of a `key = value` line by an extreme.
            0 | 1 => {
                if let Some((k, _)) = lines[i].split_once('=') {
                    let v = EXTREMES[rng.random_range(0..EXTREMES.len())];
                    lines[i] = format!("{k}= {v}");
                }
            }
            2 => {
                lines.remove(i);
            }
            3 => {
                let l = lines[i].clone();
                lines.insert(i, l);
            }
            // Flip one byte to a random ASCII character.
            4 => {
                let mut b = lines[i].clone().into_bytes();
                if !b.is_empty() {
                    let k = rng.random_range(0..b.len());
                    b[k] = rng.random_range(0x20..0x7f);
                }
                lines[i] = String::from_utf8_lossy(&b).into_owned();
            }
            // Truncate the document.
            _ => lines.truncate(i),
        }
    }
    lines.join("\n") + "\n"
}

#[test]
fn any_campaign_text_gives_a_value_or_a_typed_error() {
    let corpus = corpus();
    let mut rng = ChaCha8Rng::seed_from_u64(0x1516);
    let (mut ok, mut refused) = (0, 0);
    for case in 0..CASES {
        let base = &corpus[rng.random_range(0..corpus.len())];
        let text = mutate(base, &mut rng);
        if std::env::var_os("FUZZ_TRACE").is_some() {
            eprintln!("case {case}:\n{text}");
        }
        let outcome = std::panic::catch_unwind(|| Campaign::from_toml(&text, "fuzz.toml"));
        match outcome {
            Ok(Ok(_)) => ok += 1,
            Ok(Err(e)) => {
                // A typed error with a message that names the file.
                assert!(e.to_string().contains("fuzz.toml"), "case {case}: {e}");
                refused += 1;
            }
            Err(_) => panic!("case {case} (seed 0x1516) panicked on:\n{text}"),
        }
    }
    eprintln!("{CASES} mutated campaigns: {ok} accepted, {refused} refused, 0 panics");
    assert!(
        ok > 0 && refused > 0,
        "the mutations must reach both outcomes"
    );
}

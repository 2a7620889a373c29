//! Random mutations of valid URDFs fed to the loader: never a panic, every error names the
//! file, every model that loads holds only finite numbers.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

use telesync_core::rng::SplitMix64;
use telesync_urdf::{LoadOptions, Urdf};

const ARM7: &str = include_str!("../../../models/arm7.urdf");
const UR: &str = include_str!("data/ur_style.urdf");
const CASES: usize = 4000;

const REPLACEMENTS: [&str; 16] = [
    "nan", "NaN", "inf", "-inf", "1e309", "-1e400", "1e-400", "abc", "", "1 2", "0x10", "--1",
    "-0", "1e300", "-5", "0 0 0 0",
];

fn pick<T: Copy>(rng: &mut SplitMix64, items: &[T]) -> T {
    items[(rng.next_u64() % items.len() as u64) as usize]
}

fn index(rng: &mut SplitMix64, n: usize) -> usize {
    (rng.next_u64() % n.max(1) as u64) as usize
}

/// Byte ranges of the numbers in `text`.
fn numbers(text: &str) -> Vec<(usize, usize)> {
    let bytes = text.as_bytes();
    let mut spans = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let starts = bytes[i].is_ascii_digit()
            || (bytes[i] == b'-' && bytes.get(i + 1).is_some_and(|b| b.is_ascii_digit()));
        if starts && (i == 0 || !bytes[i - 1].is_ascii_alphanumeric() && bytes[i - 1] != b'_') {
            let start = i;
            i += 1;
            while i < bytes.len() && (bytes[i].is_ascii_digit() || b".eE-+".contains(&bytes[i])) {
                i += 1;
            }
            spans.push((start, i));
        } else {
            i += 1;
        }
    }
    spans
}

/// Byte ranges of ` name="value"` attributes in `text`.
fn attributes(text: &str) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    for (eq, _) in text.match_indices("=\"") {
        let Some(space) = text[..eq].rfind(' ') else {
            continue;
        };
        let Some(close) = text[eq + 2..].find('"') else {
            continue;
        };
        if text[space + 1..eq]
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"_:".contains(&b))
        {
            spans.push((space, eq + 2 + close + 1));
        }
    }
    spans
}

fn floor_char_boundary(text: &str, mut i: usize) -> usize {
    while !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

fn mutate(rng: &mut SplitMix64, text: &str) -> String {
    let mut text = text.to_string();
    for _ in 0..1 + index(rng, 3) {
        match index(rng, 8) {
            0 => {
                let at = floor_char_boundary(&text, index(rng, text.len()));
                text.truncate(at);
            }
            1 => {
                let spans = numbers(&text);
                if spans.len() >= 2 {
                    let (a, b) = (pick(rng, &spans), pick(rng, &spans));
                    let (first, second) = if a.0 < b.0 { (a, b) } else { (b, a) };
                    if first.1 <= second.0 {
                        text = format!(
                            "{}{}{}{}{}",
                            &text[..first.0],
                            &text[second.0..second.1],
                            &text[first.1..second.0],
                            &text[first.0..first.1],
                            &text[second.1..]
                        );
                    }
                }
            }
            2 => {
                let spans = numbers(&text);
                if !spans.is_empty() {
                    let (a, b) = pick(rng, &spans);
                    text.replace_range(a..b, pick(rng, &REPLACEMENTS));
                }
            }
            3 => {
                let spans = attributes(&text);
                if !spans.is_empty() {
                    let (a, b) = pick(rng, &spans);
                    text.replace_range(a..b, "");
                }
            }
            4 => {
                let lines: Vec<&str> = text.lines().collect();
                let drop = index(rng, lines.len());
                text = lines
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| *i != drop)
                    .map(|(_, l)| *l)
                    .collect::<Vec<_>>()
                    .join("\n");
            }
            5 => {
                let depth = pick(rng, &[10, 255, 256, 300, 20_000]);
                if let Some(at) = text.find("</robot>") {
                    let nest = format!("{}{}", "<n>".repeat(depth), "</n>".repeat(depth));
                    text.insert_str(at, &nest);
                }
            }
            6 => {
                let lines: Vec<&str> = text.lines().collect();
                let copy = index(rng, lines.len());
                let mut out: Vec<&str> = lines.clone();
                if let Some(line) = lines.get(copy) {
                    out.insert(copy, line);
                }
                text = out.join("\n");
            }
            _ => {
                let at = floor_char_boundary(&text, index(rng, text.len()));
                text.insert_str(at, pick(rng, &["<", ">", "\"", "&", "\u{0}", "<!--", "é"]));
            }
        }
    }
    text
}

/// Loads every chain of `text`; a panic fails the test with the input that caused it.
fn load_everything(text: &str) -> (usize, usize) {
    let file = Path::new("fuzz.urdf");
    let (mut loaded, mut refused) = (0, 0);
    let mut check = |message: String| {
        assert!(
            message.starts_with("fuzz.urdf"),
            "{message}\n--- input:\n{text}"
        );
        refused += 1;
    };
    match Urdf::parse(text, file) {
        Err(e) => check(e.to_string()),
        Ok(urdf) => {
            for leaf in urdf.leaves().iter().take(4) {
                match urdf.chain(&LoadOptions::tool(leaf.name.as_str())) {
                    Err(e) => check(e.to_string()),
                    Ok(chain) => {
                        for joint in &chain.model.joints {
                            let body = &joint.body;
                            assert!(
                                body.mass.is_finite() && body.com.iter().all(|x| x.is_finite())
                            );
                            assert!(body.inertia.iter().all(|x| x.is_finite()));
                            assert!(!joint.limits.lower.is_nan() && joint.armature.is_finite());
                        }
                        match chain.check_dynamics() {
                            Ok(()) => loaded += 1,
                            Err(e) => check(e.to_string()),
                        }
                    }
                }
            }
        }
    }
    (loaded, refused)
}

#[test]
fn mutated_urdfs_never_panic_and_every_error_names_the_file() {
    let mut rng = SplitMix64::new(2026);
    let (mut loaded, mut refused) = (0, 0);
    for case in 0..CASES {
        let original = if case % 2 == 0 { ARM7 } else { UR };
        let text = mutate(&mut rng, original);
        let outcome = catch_unwind(AssertUnwindSafe(|| load_everything(&text)));
        match outcome {
            Ok((l, r)) => {
                loaded += l;
                refused += r;
            }
            Err(_) => panic!("case {case} panicked; input:\n{text}"),
        }
    }
    println!(
        "{CASES} mutated URDFs: {loaded} chains loaded, {refused} refused with the file named"
    );
    assert!(
        loaded > 0 && refused > CASES / 4,
        "{loaded} loaded, {refused} refused"
    );
}

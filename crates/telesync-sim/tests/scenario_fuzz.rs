//! The scenario reader against random mutations of the paper's scenario: values replaced by NaN,
//! infinities, huge, tiny, negative numbers or values of other types, extra array entries, lines
//! deleted or repeated, the text cut short. Never a panic; every error names the file; every
//! scenario that builds stays within the bounds of what a run may ask for (a mutated duration
//! above the bound is refused, never run).

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;
use std::time::Instant;

use telesync_sim::scenario::bounds::{MAX_DURATION_S, MAX_PLANT_STEPS, MAX_SUBSTEPS, MAX_TICKS};
use telesync_sim::scenario::{Scenario, PAPER_SCENARIO};

/// SplitMix64: a seeded generator, so that every failure is reproducible from its case number.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

const VALUES: [&str; 20] = [
    "nan",
    "inf",
    "-inf",
    "1e300",
    "-1e300",
    "1e-300",
    "1e9",
    "1e6",
    "-1.0",
    "0",
    "0.0",
    "9223372036854775807",
    "-9223372036854775808",
    "\"text\"",
    "true",
    "[]",
    "[1.0, 2.0, 3.0, 4.0, 5.0]",
    "[nan, inf]",
    "{ a = 1 }",
    "1979-05-27",
];

/// One mutation of the paper's scenario.
fn mutate(rng: &mut SplitMix) -> String {
    let lines: Vec<&str> = PAPER_SCENARIO.lines().collect();
    let values: Vec<usize> = (0..lines.len())
        .filter(|&i| {
            let l = lines[i].trim_start();
            !l.starts_with('#') && !l.starts_with("[[") && (l.contains(" = ") || l.starts_with('['))
        })
        .collect();
    let mut out: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    let i = values[rng.below(values.len())];
    match rng.below(6) {
        // A value replaced.
        0 | 1 => {
            let value = VALUES[rng.below(VALUES.len())];
            out[i] = match lines[i].split_once(" = ") {
                Some((key, _)) => format!("{key} = {value}"),
                None => format!("  [{value}, {value}, {value}],"),
            };
        }
        // One number of an array replaced.
        2 => {
            let value = VALUES[rng.below(12)];
            out[i] = lines[i].replacen("0.", &format!("{value}, 0."), 1);
        }
        // An extra entry in an array.
        3 => {
            if let Some(at) = lines[i].rfind(']') {
                out[i] = format!("{}, 1.0{}", &lines[i][..at], &lines[i][at..]);
            }
        }
        // A line deleted or repeated.
        4 => {
            if rng.below(2) == 0 {
                out.remove(i);
            } else {
                out.insert(i, lines[i].to_string());
            }
        }
        // The text cut short.
        _ => {
            let text = out.join("\n");
            let mut at = rng.below(text.len());
            while !text.is_char_boundary(at) {
                at -= 1;
            }
            return text[..at].to_string();
        }
    }
    out.join("\n")
}

#[test]
fn mutated_scenarios_are_refused_with_the_file_named_or_build_within_bounds() {
    let mut rng = SplitMix(0x5EED);
    let cases = 3000;
    let (mut refused, mut built, mut panics) = (0, 0, Vec::new());
    let mut slowest = 0.0f64;
    for case in 0..cases {
        let text = mutate(&mut rng);
        let started = Instant::now();
        let result = catch_unwind(AssertUnwindSafe(|| {
            Scenario::parse(&text, Path::new("fuzz.toml")).and_then(|s| s.build())
        }));
        slowest = slowest.max(started.elapsed().as_secs_f64());
        match result {
            Err(_) => panics.push(case),
            Ok(Err(e)) => {
                refused += 1;
                assert_eq!(e.file, Path::new("fuzz.toml"), "case {case}: {e}");
                assert!(e.to_string().starts_with("fuzz.toml"), "case {case}: {e}");
            }
            Ok(Ok(setup)) => {
                built += 1;
                assert!(setup.duration <= MAX_DURATION_S, "case {case}");
                assert!(
                    setup.ticks() >= 1 && setup.ticks() <= MAX_TICKS,
                    "case {case}"
                );
                assert!(
                    setup.substeps >= 1 && setup.substeps <= MAX_SUBSTEPS,
                    "case {case}"
                );
                assert!(
                    setup.ticks() * setup.substeps <= MAX_PLANT_STEPS,
                    "case {case}"
                );
                assert!(setup.encoders.noise_rad.is_finite(), "case {case}");
                assert!(setup.camera.noise_m.is_finite(), "case {case}");
            }
        }
    }
    println!(
        "{cases} mutated scenarios: {refused} refused, {built} built, {} panicked; slowest {slowest:.3} s",
        panics.len()
    );
    assert!(panics.is_empty(), "cases that panicked: {panics:?}");
    assert!(refused > cases / 2 && built > 0);
}

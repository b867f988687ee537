//! The robot model file reader on damaged files (property test, fixed seed): the bundled TX200 model with one
//! line's value replaced by arbitrary text, or a line removed, never panics; a refusal is located at a line of
//! the file or names the offending parameter.

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use robot_proc::flexible::FlexibleModel;
use robot_proc::RobotError;

#[test]
fn damaged_model_files_never_panic_and_refusals_say_where() {
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/models/tx200.toml");
    let text = std::fs::read_to_string(file).expect("bundled model file");
    let lines: Vec<&str> = text.lines().collect();
    // Only lines that hold a value (comments and blank lines change nothing).
    let values: Vec<usize> = (0..lines.len())
        .filter(|&i| lines[i].contains('=') && !lines[i].trim_start().starts_with('#'))
        .collect();
    let config = Config {
        cases: 500,
        failure_persistence: None,
        ..Config::default()
    };
    let mut runner =
        TestRunner::new_with_rng(config, TestRng::deterministic_rng(RngAlgorithm::ChaCha));
    let value = "[-0-9.eE+a-z\"\\[\\], =]{0,30}";
    runner
        .run(
            &(0..values.len(), value, any::<bool>()),
            |(k, v, remove)| {
                let i = values[k];
                let mut edited: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
                if remove {
                    edited.remove(i);
                } else if let Some((key, _)) = lines[i].split_once('=') {
                    edited[i] = format!("{key}= {v}");
                }
                let damaged = edited.join("\n");
                let total = damaged.lines().count().max(1);
                match FlexibleModel::from_toml_str(&damaged, "tx200.toml") {
                    Ok(_) => {}
                    Err(RobotError::Parse { line, .. }) => {
                        prop_assert!((1..=total + 1).contains(&line), "line {line} of {total}")
                    }
                    Err(RobotError::InvalidParameter { name, .. }) => {
                        prop_assert!(!name.is_empty(), "a refusal names its parameter")
                    }
                    Err(e) => prop_assert!(false, "unexpected refusal: {e}"),
                }
                Ok(())
            },
        )
        .unwrap();
}

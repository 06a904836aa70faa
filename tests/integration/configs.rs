//! Scenario files: the shipped ones load and build, each environment's default file is its
//! built-in default, every key is documented, and bad keys or values are refused with their
//! dotted path. The first tests run over every registered environment.

use env_core::batch::{AutoresetMode, OwnedBuffers};
use env_core::config::{ConfigError, KeySpec, apply_overrides, lint_specs, load_file, parse_override};
use env_core::registry::{self, ENVS, Threads};
use env_core::tasks::LineFollowConfig;
use std::path::PathBuf;

fn configs_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../configs")
}

fn load(text: &str) -> Result<LineFollowConfig, ConfigError> {
    LineFollowConfig::from_toml_str(text, "test.toml")
}

/// `configs/README.md` is the generated reference of every key of every environment;
/// regenerate it with `UPDATE_CONFIG_DOCS=1`.
#[test]
fn config_reference_is_up_to_date() {
    let path = configs_dir().join("README.md");
    let generated = registry::configs_readme();
    if std::env::var_os("UPDATE_CONFIG_DOCS").is_some() {
        std::fs::write(&path, &generated).unwrap();
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == generated,
        "configs/README.md is stale: run UPDATE_CONFIG_DOCS=1 cargo test -p wheelgym-tests config_reference"
    );
    for e in ENVS {
        let one = registry::config_reference(e.id).unwrap();
        assert!(one.starts_with(&format!("# {} configuration keys", e.id)));
        for s in e.sections() {
            assert!(one.contains(s.title), "{}: {}", e.id, s.title);
        }
    }
}

#[test]
fn every_key_is_documented_with_an_admissible_default() {
    for e in ENVS {
        let keys: Vec<&KeySpec> = e.sections().iter().flat_map(|s| s.keys.iter().copied()).collect();
        let problems = lint_specs(&keys);
        assert!(problems.is_empty(), "{}: {problems:#?}", e.id);
    }
}

/// Every file in `configs/` is a shipped scenario of exactly one environment, and each one
/// loads, builds a batch that resets and steps, and keeps its observations finite.
#[test]
fn every_shipped_scenario_loads_and_builds() {
    let mut listed = std::collections::BTreeSet::new();
    for e in ENVS {
        assert!(e.test_only || !e.configs.is_empty(), "{} ships no scenario", e.id);
        for name in e.configs {
            assert!(listed.insert(*name), "{name} is listed twice");
            let table = load_file(&configs_dir().join(name)).unwrap_or_else(|err| panic!("{name}: {err}"));
            e.validate(&table).unwrap_or_else(|err| panic!("{name}: {err}"));
            let mut b = e.build(&table, 3, 0, AutoresetMode::NextStep, Threads::Own(Some(1))).unwrap();
            let (n, spec) = (b.num_envs(), b.spec().clone());
            let mut bufs = OwnedBuffers::new(n, &spec);
            b.reset(Some(1), &mut bufs.obs).unwrap();
            let mut actions = vec![0.0; n * spec.action_dim()];
            for _ in 0..10 {
                b.baseline_actions(&mut actions).unwrap();
                b.step(&actions, bufs.view()).unwrap();
            }
            assert!(bufs.obs.iter().all(|v| v.is_finite()), "{name}");
        }
    }
    for entry in std::fs::read_dir(configs_dir()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let name = path.file_name().unwrap().to_string_lossy().to_string();
            assert!(listed.contains(name.as_str()), "{name} is in configs/ but no registry entry lists it");
        }
    }
}

/// Each environment's default file (its first shipped scenario) is the key specs' defaults:
/// both build batches that step identically, bit for bit, and draw the same parameters.
#[test]
fn the_default_file_is_the_built_in_default() {
    for e in ENVS.iter().filter(|e| !e.configs.is_empty()) {
        let from_file = load_file(&configs_dir().join(e.configs[0])).unwrap();
        let outputs = |table: &toml::Table| {
            let mut b = e.build(table, 4, 3, AutoresetMode::SameStep, Threads::Own(Some(1))).unwrap();
            let spec = b.spec().clone();
            let n = b.num_envs();
            let mut obs = vec![0.0; n * spec.obs_dim()];
            b.reset(None, &mut obs).unwrap();
            let mut params = vec![0.0; n * spec.param_names.len()];
            b.params(&mut params).unwrap();
            let mut state = vec![0.0; n * spec.state_names.len()];
            b.state(&mut state).unwrap();
            let bits = obs.iter().map(|v| v.to_bits() as u64).chain(params.iter().chain(&state).map(|v| v.to_bits()));
            (format!("{spec:?}"), bits.collect::<Vec<u64>>())
        };
        assert_eq!(outputs(&from_file), outputs(&toml::Table::new()), "{}: {}", e.id, e.configs[0]);
    }
    let built_in = LineFollowConfig::default();
    assert_eq!(built_in.robot.drive.nominal(), env_core::models::DriveParams::proposed());
}

fn message(text: &str) -> String {
    load(text).unwrap_err().to_string()
}

#[test]
fn an_unknown_key_is_refused_with_a_suggestion() {
    let m = message("[robot]\nplatfrom_mass = 7.0\n");
    assert!(m.contains("robot.platfrom_mass") && m.contains("robot.platform_mass"), "{m}");
    let m = message("[robots]\nplatform_mass = 7.0\n");
    assert!(m.contains("robots"), "{m}");
    let m = message("[[ruler]]\ndistanse = 0.1\n");
    assert!(m.contains("ruler[0].distanse") && m.contains("distance"), "{m}");
}

#[test]
fn a_bad_value_is_refused_with_its_path_the_value_and_what_was_expected() {
    let m = message("[robot]\nplatform_mass = -3.0\n");
    assert!(m.contains("robot.platform_mass") && m.contains("-3") && m.contains("> 0"), "{m}");
    let m = message("[motor]\ngear_ratio = \"nineteen\"\n");
    assert!(m.contains("motor.gear_ratio") && m.contains("nineteen"), "{m}");
    let m = message("[robot]\nplatform_mass = { uniform = [9.0, 5.0] }\n");
    assert!(m.contains("robot.platform_mass"), "{m}");
    let m = message("[course]\nkind = \"triangle\"\n");
    assert!(m.contains("course.kind") && m.contains("oval"), "{m}");
    let m = message("[task]\ncontrol_period = 0.0\n");
    assert!(m.contains("task.control_period"), "{m}");
    let m = message("[[ruler]]\ndistance = 0.1\n[[ruler]]\ncells = -4\n");
    assert!(m.contains("ruler[1].cells") && m.contains("-4"), "{m}");
    let m = message("[course]\nkind = \"straight\"\nradius = 2.0\n");
    assert!(m.contains("course.radius") && m.contains("straight"), "{m}");
    let m = message("[task]\ntime_limit = 0.001\n");
    assert!(m.contains("task.time_limit"), "{m}");
    let five = "[[ruler]]\n".repeat(5);
    assert!(message(&five).contains("ruler"));
    // A radius the key admits but whose pieces no longer meet to rounding: an error, not a
    // panic in the course's constructor.
    let m = message("[course]\nkind = \"quarter_circles\"\nradius = 1e292\n");
    assert!(m.contains("course.radius") && m.contains("a valid course"), "{m}");
    // A drive parameter a million times out of scale (an exponent too many).
    let m = message("[motor]\ngear_ratio = 1e308\n");
    assert!(m.contains("motor.gear_ratio") && m.contains("times the default"), "{m}");
}

#[test]
fn overrides_reach_every_key_and_bad_ones_are_refused() {
    let mut t = load_file(&configs_dir().join("line_follow.toml")).unwrap();
    let o = [
        "robot.platform_mass=9.0",
        "ruler[0].distance=0.2",
        "task.terminate_on_line_lost=false",
        "course.kind=\"circle\"",
    ]
    .map(|s| parse_override(s).unwrap());
    let mut t2 = t.clone();
    t2.get_mut("course").unwrap().as_table_mut().unwrap().remove("straight_length");
    apply_overrides(&mut t2, &o).unwrap();
    let cfg = LineFollowConfig::from_table(&t2).unwrap();
    assert_eq!(cfg.robot.drive.nominal().platform_mass, 9.0);
    assert_eq!(cfg.rulers[0].distance.mean_or_value(), 0.2);
    assert!(!cfg.terminate_on_line_lost);
    let bad = [parse_override("robot.platform_mass.x=1").unwrap()];
    assert!(matches!(apply_overrides(&mut t, &bad), Err(ConfigError::BadOverride { .. })));
    let typo = [parse_override("robot.mass=8").unwrap()];
    apply_overrides(&mut t, &typo).unwrap();
    let m = LineFollowConfig::from_table(&t).unwrap_err().to_string();
    assert!(m.contains("robot.mass"), "{m}");
}

#[test]
fn an_impossible_robot_is_refused() {
    // A full model without inductance.
    let m = message("[motor]\ninductance = 0.0\n");
    assert!(m.contains("motor.inductance"), "{m}");
    // The reduced model ignores the inductance.
    load("[motor]\nmodel = \"reduced\"\n").unwrap();
}

/// Every environment's docs page exists, and the README's table lists every user-facing one
/// with its page.
#[test]
fn every_environment_has_its_docs_page_and_a_readme_row() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    for e in ENVS {
        let page =
            std::fs::read_to_string(root.join(e.docs)).unwrap_or_else(|err| panic!("{}: {}: {err}", e.id, e.docs));
        assert!(page.contains(e.id), "{}: its page {} does not name it", e.id, e.docs);
        if !e.test_only {
            let row = readme.lines().find(|l| l.starts_with(&format!("| `{}` |", e.id)));
            assert!(row.is_some_and(|r| r.contains(e.docs)), "README.md: no row for {} linking {}", e.id, e.docs);
        }
    }
}

/// Every registered environment with the text of each of its shipped scenario files (and an
/// empty file, its defaults).
fn scenario_texts() -> Vec<(&'static str, String)> {
    let mut out = Vec::new();
    for e in ENVS.iter().filter(|e| !e.test_only) {
        out.push((e.id, String::new()));
        for c in e.configs {
            out.push((e.id, std::fs::read_to_string(configs_dir().join(c)).unwrap()));
        }
    }
    out
}

/// One random edit of a scenario's text: where (a fraction of the length), how much, what.
#[derive(Clone, Debug)]
enum Edit {
    Cut(f64, usize),
    Insert(f64, String),
    Replace(f64, usize, String),
    DuplicateLine(f64),
}

fn apply(text: &str, edits: &[Edit]) -> String {
    let mut t: Vec<char> = text.chars().collect();
    let at = |f: f64, len: usize| ((f * len as f64) as usize).min(len);
    for e in edits {
        match e {
            Edit::Cut(f, n) => {
                let i = at(*f, t.len());
                let j = (i + n).min(t.len());
                t.drain(i..j);
            }
            Edit::Insert(f, s) => {
                let i = at(*f, t.len());
                t.splice(i..i, s.chars());
            }
            Edit::Replace(f, n, s) => {
                let i = at(*f, t.len());
                let j = (i + n).min(t.len());
                t.splice(i..j, s.chars());
            }
            Edit::DuplicateLine(f) => {
                let s: String = t.iter().collect();
                let mut lines: Vec<&str> = s.split_inclusive('\n').collect();
                if !lines.is_empty() {
                    let k = at(*f, lines.len() - 1);
                    lines.insert(k, lines[k]);
                }
                t = lines.concat().chars().collect();
            }
        }
    }
    t.into_iter().collect()
}

fn edit() -> impl Strategy<Value = Edit> {
    let bits = prop::sample::select(vec![
        "=",
        "[",
        "]",
        "[[",
        "]]",
        "{",
        "}",
        "\"",
        "'",
        "#",
        ",",
        ".",
        "\n",
        " = ",
        "-",
        "e999",
        "nan",
        "inf",
        "-inf",
        "1e-400",
        "1e308",
        "-0.0",
        "0",
        "true",
        "0x10",
        "[robot]",
        "[[ruler]]",
        "uniform",
        "=[1,",
        "{ uniform = [3, 1] }",
        "{ normal = [0, -1] }",
        "k = 1\n",
        "é",
        "😀",
    ])
    .prop_map(String::from);
    let piece = prop_oneof![bits, "\\PC{0,8}"];
    prop_oneof![
        (0.0..1.0f64, 0usize..40).prop_map(|(f, n)| Edit::Cut(f, n)),
        (0.0..1.0f64, piece.clone()).prop_map(|(f, s)| Edit::Insert(f, s)),
        (0.0..1.0f64, 0usize..12, piece).prop_map(|(f, n, s)| Edit::Replace(f, n, s)),
        (0.0..1.0f64).prop_map(Edit::DuplicateLine),
    ]
}

use proptest::prelude::*;

/// `WHEELGYM_FUZZ_SCALE` multiplies the cases (as in the Python hostile-input tests): e.g.
/// `WHEELGYM_FUZZ_SCALE=50 cargo test --release -p wheelgym-tests --test integration scenario_text`.
fn fuzz_scale() -> u32 {
    std::env::var("WHEELGYM_FUZZ_SCALE").ok().and_then(|s| s.parse().ok()).unwrap_or(1).max(1)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 160 * fuzz_scale(), .. ProptestConfig::default() })]

    /// Whatever a scenario file's text is (a shipped one, or an environment's defaults, with a
    /// few random edits), reading and building it is a batch that resets and steps to finite
    /// observations under its baseline, or an error with a message: never a panic.
    #[test]
    fn any_scenario_text_builds_or_is_an_error(
        which in 0usize..64,
        edits in prop::collection::vec(edit(), 1..5),
    ) {
        let scenarios = scenario_texts();
        let (id, text) = &scenarios[which % scenarios.len()];
        let edited = apply(text, &edits);
        let table = match env_core::config::parse_toml(&edited, "fuzzed.toml") {
            Ok(t) => t,
            Err(e) => {
                prop_assert!(!e.to_string().is_empty());
                return Ok(());
            }
        };
        let mut batch = match registry::AnyBatch::build(id, &table, 2, 0, AutoresetMode::NextStep, Threads::Own(Some(1))) {
            Ok(b) => b,
            Err(e) => {
                prop_assert!(!e.to_string().is_empty());
                return Ok(());
            }
        };
        let mut bufs = OwnedBuffers::new(2, batch.spec());
        batch.reset(Some(0), &mut bufs.obs).unwrap();
        let mut actions = vec![0.0f32; 2 * batch.spec().action_dim()];
        for _ in 0..3 {
            batch.baseline_actions(&mut actions).unwrap_or_else(|e| panic!("{id}: {e}, from\n{edited}"));
            batch.step(&actions, bufs.view()).unwrap_or_else(|e| panic!("{id}: {e}, from\n{edited}"));
            prop_assert!(bufs.obs.iter().all(|x| x.is_finite()), "{id}: non-finite observation from\n{edited}");
        }
    }
}

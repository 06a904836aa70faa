//! Scenario files: the shipped ones load, the default file is the built-in default, every key
//! is documented, and bad keys or values are refused with their dotted path.

use env_core::config::{ConfigError, apply_overrides, lint_specs, load_file, parse_override};
use env_core::tasks::line_follow::config::keys;
use env_core::tasks::{LineFollowConfig, LineFollowTask, Task};
use std::path::PathBuf;

fn configs_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../configs")
}

fn load(text: &str) -> Result<LineFollowConfig, ConfigError> {
    LineFollowConfig::from_toml_str(text, "test.toml")
}

/// `configs/README.md` is the generated reference of every key; regenerate it with
/// `UPDATE_CONFIG_DOCS=1`.
#[test]
fn config_reference_is_up_to_date() {
    let path = configs_dir().join("README.md");
    let generated = keys::reference_markdown();
    if std::env::var_os("UPDATE_CONFIG_DOCS").is_some() {
        std::fs::write(&path, &generated).unwrap();
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == generated,
        "configs/README.md is stale: run UPDATE_CONFIG_DOCS=1 cargo test -p wheelgym-tests config_reference"
    );
}

#[test]
fn every_key_is_documented_with_an_admissible_default() {
    let problems = lint_specs(&keys::all());
    assert!(problems.is_empty(), "{problems:#?}");
}

#[test]
fn every_shipped_scenario_loads_and_builds() {
    let mut count = 0;
    for entry in std::fs::read_dir(configs_dir()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let cfg = LineFollowConfig::from_file(&path, &[]).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            let task = LineFollowTask::new(cfg);
            assert!(task.spec().obs_dim() >= 4);
            count += 1;
        }
    }
    assert!(count >= 5, "only {count} scenarios found");
}

/// The shipped default file and the key specs' defaults describe the same scenario.
#[test]
fn the_default_file_is_the_built_in_default() {
    let from_file = LineFollowConfig::from_file(&configs_dir().join("line_follow.toml"), &[]).unwrap();
    let built_in = LineFollowConfig::default();
    assert_eq!(from_file.drive, built_in.drive);
    assert_eq!(from_file.rulers, built_in.rulers);
    assert_eq!(from_file.encoder, built_in.encoder);
    assert_eq!(format!("{:?}", from_file.course), format!("{:?}", built_in.course));
    assert_eq!(LineFollowTask::new(from_file).spec(), LineFollowTask::new(built_in.clone()).spec());
    assert_eq!(built_in.drive.nominal(), env_core::models::DriveParams::proposed());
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
    assert_eq!(cfg.drive.nominal().platform_mass, 9.0);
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

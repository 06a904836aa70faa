//! The main job for now: run the paper's baseline ruler law (4.8)–(4.9, corrected) on a
//! LineFollow scenario, print the episode's figures and draw the trajectory over the course.
//!
//! ```text
//! cargo run --release -p env-core --example baseline -- [--config configs/line_follow.toml]
//!     [--set key=value]... [--seed N] [--out out/baseline.png]
//! ```

use env_core::batch::{AutoresetMode, Batch, OwnedBuffers};
use env_core::config::parse_override;
use env_core::tasks::{LineFollowConfig, LineFollowTask};
use plotters::prelude::*;
use std::path::PathBuf;

struct Args {
    config: PathBuf,
    overrides: Vec<(String, toml::Value)>,
    seed: u64,
    out: PathBuf,
}

fn parse_args() -> Result<Args, String> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut args = Args {
        config: root.join("configs/line_follow.toml"),
        overrides: Vec::new(),
        seed: 0,
        out: PathBuf::from("out/baseline.png"),
    };
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        let mut value = |name: &str| it.next().ok_or(format!("{name} needs a value"));
        match a.as_str() {
            "--config" => args.config = PathBuf::from(value("--config")?),
            "--set" => args.overrides.push(parse_override(&value("--set")?).map_err(|e| e.to_string())?),
            "--seed" => args.seed = value("--seed")?.parse().map_err(|e| format!("--seed: {e}"))?,
            "--out" => args.out = PathBuf::from(value("--out")?),
            "-h" | "--help" => {
                println!(
                    "Runs the baseline ruler law on a LineFollow scenario, prints the episode figures and writes a PNG.\n\n\
                     Options:\n  --config PATH    scenario file (default configs/line_follow.toml)\n  \
                     --set KEY=VALUE  override a config key, e.g. --set robot.platform_mass=9 (repeatable)\n  \
                     --seed N         seed of the env's random stream (default 0)\n  \
                     --out PATH       where to write the PNG (default out/baseline.png)"
                );
                std::process::exit(0);
            }
            other => return Err(format!("unknown argument `{other}` (try --help)")),
        }
    }
    Ok(args)
}

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let args = parse_args()?;
    let config = LineFollowConfig::from_file(&args.config, &args.overrides)?;
    let task = LineFollowTask::new(config);
    let mut batch = Batch::new(task, 1, args.seed, AutoresetMode::Disabled, Some(1))?;
    let mut bufs = OwnedBuffers::for_batch(&batch);
    batch.reset(None, &mut bufs.obs)?;
    let mut action = [0.0f32; 2];
    let mut path = vec![];
    let mut state = vec![0.0; batch.spec().state_names.len()];
    let mut total_reward = 0.0f64;
    let end = loop {
        batch.state(&mut state)?;
        path.push((state[0], state[1]));
        batch.baseline_actions(&mut action)?;
        batch.step(&action, bufs.view())?;
        total_reward += bufs.rewards[0] as f64;
        if bufs.end_reason[0] != 0 {
            batch.state(&mut state)?;
            path.push((state[0], state[1]));
            break batch.spec().end_reason_names()[bufs.end_reason[0] as usize];
        }
    };
    let names = &batch.spec().metric_names;
    let metric = |name: &str| bufs.final_metrics[names.iter().position(|n| n == name).unwrap()];
    println!("LineFollow-v0, baseline ruler law (4.8)-(4.9), config {}", args.config.display());
    println!("  episode end        {end} after {:.2} s", metric("time"));
    println!("  distance           {:.3} m along the line", metric("distance"));
    println!("  mean |deviation|   {:.2} mm", 1e3 * metric("mean_abs_deviation"));
    println!("  max |deviation|    {:.2} mm", 1e3 * metric("max_abs_deviation"));
    println!("  energy             {:.1} J drawn from the battery", metric("energy"));
    println!("  return             {:.3}", total_reward);

    let env = batch.env(0);
    let course = env.course();
    let course_pts: Vec<(f64, f64)> = (0..=2000)
        .map(|k| {
            let p = course.point_at(course.length() * k as f64 / 2000.0);
            (p.x, p.y)
        })
        .collect();
    draw(
        &args.out,
        &course_pts,
        &path,
        &format!(
            "baseline: {:.1} m in {:.1} s, mean |dev| {:.1} mm, max {:.1} mm, {:.0} J ({})",
            metric("distance"),
            metric("time"),
            1e3 * metric("mean_abs_deviation"),
            1e3 * metric("max_abs_deviation"),
            metric("energy"),
            end
        ),
    )?;
    println!("  trajectory         {}", args.out.display());
    Ok(())
}

fn draw(
    out: &std::path::Path,
    course: &[(f64, f64)],
    path: &[(f64, f64)],
    title: &str,
) -> Result<(), Box<dyn std::error::Error>> {
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir)?;
    }
    plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular())
        .map_err(|_| "could not load the DejaVu font")?;
    let all = course.iter().chain(path);
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in all {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    // Equal scales on both axes, with a margin.
    let span = (x1 - x0).max(y1 - y0) * 0.55 + 0.2;
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let root = BitMapBackend::new(out, (1000, 1000)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(55)
        .build_cartesian_2d(cx - span..cx + span, cy - span..cy + span)?;
    chart.configure_mesh().x_desc("x (m)").y_desc("y (m)").label_style(("sans-serif", 16)).draw()?;
    chart
        .draw_series(LineSeries::new(course.iter().copied(), ShapeStyle::from(&BLACK.mix(0.35)).stroke_width(8)))?
        .label("painted line")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.mix(0.35).stroke_width(8)));
    chart
        .draw_series(LineSeries::new(path.iter().copied(), RED.stroke_width(2)))?
        .label("axle midpoint A")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)));
    chart
        .draw_series(std::iter::once(Circle::new(path[0], 6, BLUE.filled())))?
        .label("start")
        .legend(|(x, y)| Circle::new((x + 10, y), 5, BLUE.filled()));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .label_font(("sans-serif", 16))
        .draw()?;
    root.present()?;
    Ok(())
}

//! The paper sweep (Sect. 4.1), the deployment mission (Sect. 4.3) and the averaged-vs-periodic
//! comparison with the HOV-PID baseline only, the controller this crate has on its own:
//! `cargo run -p tsov-fish --example pid_paper -- OUT_DIR [periodic]`.

use std::path::PathBuf;

use tsov_fish::deploy::{DeployConfig, deploy_mission};
use tsov_fish::experiments::PAPER_TARGETS;
use tsov_fish::figures::{deploy_figures, paper_figures};
use tsov_fish::open_loop::{InputProfile, compare_open_loop, comparison_table};
use tsov_fish::{ControllerFactory, PeriodicPlant, PlantKind, SweepConfig, paper_sweep};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let out = PathBuf::from(args.next().unwrap_or_else(|| "out/pid".to_owned()));
    let plant = match args.next() {
        Some(p) => p.parse::<PlantKind>()?,
        None => PlantKind::Averaged,
    };
    let mut config = SweepConfig::paper();
    config.plant = plant;
    let results = paper_sweep(&[ControllerFactory::pid()], &PAPER_TARGETS, &config);
    let mut files = results.write(&out.join("paper"))?;
    files.extend(paper_figures(
        &results,
        &out.join("paper"),
        Some("hov-pid"),
    )?);
    println!("{}", results.terminal_error_table());
    println!("sweep wall time {:.2} s", results.wall_time_s);

    let mut deploy = DeployConfig::new(6, 1);
    deploy.plant = plant;
    let mission = deploy_mission(&ControllerFactory::pid(), &deploy);
    files.extend(mission.write(&out.join("deploy"))?);
    files.extend(deploy_figures(&mission, &out.join("deploy"))?);
    println!(
        "deploy: tour {:.3} m (optimum {:?}, gap {:?}), {} legs, {:.0} s, all arrived: {}",
        mission.tour_length_m,
        mission.optimal_tour_length_m,
        mission.ga_gap,
        mission.legs.len(),
        mission.total_time_s,
        mission.all_arrived
    );

    let rows = compare_open_loop(&InputProfile::standard(60), 1.0, &PeriodicPlant::new());
    println!("{}", comparison_table(&rows));
    for f in files
        .iter()
        .filter(|f| f.extension().is_some_and(|e| e == "png" || e == "json"))
    {
        println!("{}", f.display());
    }
    Ok(())
}

//! Table I in simulation with the energy model's exact map (the hand's own workspace):
//! `cargo run --release -p pom-control --example table1_model_map [waypoints]`.

use pom_control::experiments::{Controller, Plant, TABLE_ONE, TableOneParams, table_one_object};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let waypoints = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(500);
    let params = TableOneParams {
        waypoints,
        ..TableOneParams::default()
    };
    let plant = Plant::nominal();
    println!("| object | T (cm) | R (cm) | ours 100 | paper 100 | ours 300 | paper 300 |");
    println!("|---|---|---|---|---|---|---|");
    for paper in &TABLE_ONE {
        let start = std::time::Instant::now();
        let row = table_one_object(paper, &plant, Controller::Model, &params)?;
        println!(
            "| {} | {:?} | {:.2} | {}/{:.1} | {}/{:.1} | {}/{:.1} | {}/{:.1} | ({:.1} s)",
            row.object,
            row.sides_cm,
            row.radius_cm,
            row.completed_100,
            row.traveled_100_cm,
            paper.completed_100,
            paper.traveled_100_cm,
            row.completed_300,
            row.traveled_300_cm,
            paper.completed_300,
            paper.traveled_300_cm,
            start.elapsed().as_secs_f64()
        );
    }
    Ok(())
}

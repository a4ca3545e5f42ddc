//! Prints every region's objects with their smallest horizontal width and true feasibility:
//! `cargo run --example object_table`.

use guider_sim::{defaults, truth::object_geometry};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let world = defaults::warehouse()?;
    for (i, r) in world.regions().iter().enumerate() {
        println!("{} ({}):", r.name, r.table);
        for name in world.object_names(i) {
            let g = object_geometry(&world, i, name).ok_or("object")?;
            println!(
                "  {name:16} width {:.3} m  feasible {:5}  grasp point {:?}",
                g.min_width, g.feasible, g.grasp_point
            );
        }
    }
    Ok(())
}

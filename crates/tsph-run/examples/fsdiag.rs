use tsph_core::operators::PairContext;
use tsph_core::step::{update_density_and_surface, Neighbourhood};
use tsph_run::{build, validate};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let case = validate::load_case(std::path::Path::new(&args[1])).unwrap();
    let m = build::build(&case);
    let mut parts = m.particles;
    let k = m.params.kernel();
    let nb = Neighbourhood::rebuild(&mut parts, k.support(), &m.params);
    update_density_and_surface(&mut parts, &nb, &m.params);
    let ctx = PairContext {
        pos: &parts.pos,
        mass: &parts.mass,
        rho: &parts.rho,
        nl: &nb.fluid,
        kernel: &k,
    };
    let divr = ctx.div_r();
    let dx = case.spacing;
    for &(x, z) in &[
        (0.5, 0.49),
        (0.5, 0.47),
        (0.5, 0.45),
        (0.01, 0.49),
        (0.03, 0.49),
        (0.01, 0.47),
        (0.03, 0.47),
        (0.01, 0.25),
        (0.01, 0.01),
        (0.5, 0.01),
    ] {
        if let Some(i) = (0..parts.len()).find(|&i| {
            parts.is_fluid(i)
                && (parts.pos[i].x - x).abs() < dx / 4.0
                && (parts.pos[i].z - z).abs() < dx / 4.0
        }) {
            println!(
                "({x},{z}) divr={:.3} rho/rho0={:.4}",
                divr[i],
                parts.rho[i] / 1000.0
            );
        }
    }
}

use tsph_core::step::Solver;
use tsph_run::{build, validate};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let case =
        validate::load_case(std::path::Path::new(&args[1])).unwrap_or_else(|e| panic!("{e}"));
    let steps: usize = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(200);
    let m = build::build(&case);
    let mut parts = m.particles;
    println!(
        "fluid {} wall {}",
        parts.count(tsph_core::particles::Kind::Fluid),
        parts.count(tsph_core::particles::Kind::Wall)
    );
    let mut s = Solver::new(m.params.clone());
    let t0 = std::time::Instant::now();
    for k in 0..steps {
        let before: Vec<(u64, f64)> = (0..parts.len())
            .map(|i| (parts.id[i], parts.vel[i].z))
            .collect();
        let _ = before;
        match s.step(&mut parts) {
            Ok(st) => {
                if k < 3 {
                    for &(x, z) in &[
                        (0.49, 0.49),
                        (0.49, 0.47),
                        (0.49, 0.45),
                        (0.49, 0.25),
                        (0.49, 0.03),
                        (0.49, 0.01),
                    ] {
                        if let Some(i) = (0..parts.len()).find(|&i| {
                            parts.is_fluid(i)
                                && (parts.pos[i].x - x).abs() < 0.005
                                && (parts.pos[i].z - z).abs() < 0.005
                        }) {
                            println!(
                                "   z={z}: vz={:.4e} p={:.1} rho={:.4} surf={}",
                                parts.vel[i].z,
                                parts.p[i],
                                parts.rho[i] / 1000.0,
                                parts.surface[i]
                            );
                        }
                    }
                }
                if k % (steps / 10).max(1) == 0 || k + 1 == steps {
                    // bottom pressure: max fluid pressure
                    let pmax = (0..parts.len())
                        .filter(|&i| parts.is_fluid(i))
                        .map(|i| parts.p[i])
                        .fold(0.0, f64::max);
                    let zmin = (0..parts.len())
                        .filter(|&i| parts.is_fluid(i))
                        .map(|i| parts.pos[i].z)
                        .fold(1e9, f64::min);
                    let zmax = (0..parts.len())
                        .filter(|&i| parts.is_fluid(i))
                        .map(|i| parts.pos[i].z)
                        .fold(-1e9, f64::max);
                    let imax = (0..parts.len())
                        .filter(|&i| parts.is_fluid(i))
                        .max_by(|&a, &b| parts.vel[a].length().total_cmp(&parts.vel[b].length()))
                        .unwrap();
                    println!(
                        "  umax at {:?} v={:?} surf={} p={:.1}",
                        parts.pos[imax], parts.vel[imax], parts.surface[imax], parts.p[imax]
                    );
                    println!(
                        "   front x = {:.4}  T = {:.3} Z/L = {:.3}",
                        (0..parts.len())
                            .filter(|&i| parts.is_fluid(i))
                            .map(|i| parts.pos[i].x)
                            .fold(0.0, f64::max),
                        s.time * (2.0 * 9.81 / 0.146f64).sqrt(),
                        (0..parts.len())
                            .filter(|&i| parts.is_fluid(i))
                            .map(|i| parts.pos[i].x)
                            .fold(0.0, f64::max)
                            / 0.146
                    );
                    println!("step {k} t={:.4} dt={:.2e} it={} res={:.1e} surf={} umax={:.3e} vol={:.2e} pmax={:.1} zmin={:.4} zmax={:.4}", s.time, st.dt, st.ppe.iterations, st.ppe.residual, st.n_surface, st.u_max, st.volume_error, pmax, zmin, zmax);
                }
            }
            Err(e) => {
                println!("{e}");
                break;
            }
        }
    }
    println!("wall {:.2}s", t0.elapsed().as_secs_f64());
}
#[allow(dead_code)]
fn unused() {}

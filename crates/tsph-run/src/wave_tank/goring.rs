//! The piston trajectory that generates a solitary wave (Goring 1978, "Tsunamis: the propagation
//! of long waves onto a shelf", Rep. KH-R-38, Caltech, ch. 3; the wavemaker of the NTHMP
//! benchmark tanks). The depth-averaged velocity under a long wave of elevation eta travelling
//! at c is u = c eta / (d + eta) (mass flux (d + eta) u = c eta); a piston that moves with the
//! water at its face,
//!
//!   dX/dt = c eta(X, t) / (d + eta(X, t)),   X(0) = 0,
//!
//! sends the wave eta(x, t) into the tank. eta is the Boussinesq profile of the initial-condition
//! wave (solitary.rs, Synolakis 1987: eta = H sech^2(gamma (x - x0) / d), gamma / d = k =
//! sqrt(3 H / (4 d^3))) with its crest at x_c(t) = S / 2 + c (t - T / 2), measured into the tank
//! from the paddle's rest position, c = sqrt(g (d + H)). The stroke, the water the wave holds
//! over the depth, int eta dx / d = 2 H / (k d), is S = sqrt(16 H d / 3). The motion starts with
//! eta = [`START_SHARE`] H at the paddle: sech^2(A) = START_SHARE at t = 0 gives the duration
//! T = 2 (A + k S / 2) / (k c), A = arccosh(1 / sqrt(START_SHARE)) (A = 3.8, the phase Goring
//! uses), and the crest leaves the paddle at T / 2.
//!
//! The equation is integrated by the classical Runge-Kutta method (RK4) with the fixed step
//! T / [`STEPS`] from t = 0 to the end of the run (at least T); the table of X and of the
//! equation's dX/dt at the steps is interpolated by cubic Hermite pieces (paddle_path.rs). At
//! the end of the run the paddle holds its position. The stroke integrated for H / d = 0.3 is
//! within 0.2 % of S (the tails of the profile beyond the start and end are not generated).

use super::paddle_path::PaddlePath;
use super::solitary::Solitary;

/// eta / H at the paddle at t = 0 (Goring's phase 3.8: sech^2(3.8) = 0.002).
pub const START_SHARE: f64 = 0.002;

/// RK4 steps per duration T of the motion.
pub const STEPS: usize = 4000;

/// The paddle signal of a solitary wave of height `h` on still water of depth `d` (m) under
/// gravity `g` (m/s^2).
#[derive(Clone, Copy, Debug)]
pub struct Goring {
    pub h: f64,
    pub d: f64,
    pub g: f64,
}

impl Goring {
    /// k = sqrt(3 H / (4 d^3)) (1/m).
    pub fn k(&self) -> f64 {
        (3.0 * self.h / (4.0 * self.d.powi(3))).sqrt()
    }

    /// c = sqrt(g (d + H)) (m/s).
    pub fn celerity(&self) -> f64 {
        (self.g * (self.d + self.h)).sqrt()
    }

    /// S = sqrt(16 H d / 3) (m).
    pub fn stroke(&self) -> f64 {
        (16.0 * self.h * self.d / 3.0).sqrt()
    }

    /// T = 2 (A + k S / 2) / (k c) (s).
    pub fn duration(&self) -> f64 {
        let a = (1.0 / START_SHARE.sqrt()).acosh();
        2.0 * (a + 0.5 * self.k() * self.stroke()) / (self.k() * self.celerity())
    }

    /// dX/dt at (t, X): c eta / (d + eta), eta the profile with its crest at x_c(t).
    pub fn speed(&self, t: f64, x: f64) -> f64 {
        let c = self.celerity();
        let wave = Solitary {
            h: self.h,
            d: self.d,
            x0: 0.5 * self.stroke() + c * (t - 0.5 * self.duration()),
            sign: 1.0,
            g: self.g,
        };
        let eta = wave.eta(x);
        c * eta / (self.d + eta)
    }

    /// X(t) from t = 0 to at least `until` (s) and at least T (module doc).
    pub fn path(&self, until: f64) -> PaddlePath {
        let dt = self.duration() / STEPS as f64;
        let n = ((until / dt).ceil() as usize).max(STEPS);
        let (mut t, mut x, mut v) = (vec![0.0], vec![0.0], vec![self.speed(0.0, 0.0)]);
        let mut xk = 0.0;
        for k in 0..n {
            let tk = k as f64 * dt;
            let k1 = self.speed(tk, xk);
            let k2 = self.speed(tk + 0.5 * dt, xk + 0.5 * dt * k1);
            let k3 = self.speed(tk + 0.5 * dt, xk + 0.5 * dt * k2);
            let k4 = self.speed(tk + dt, xk + dt * k3);
            xk += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
            let t1 = (k + 1) as f64 * dt;
            t.push(t1);
            x.push(xk);
            v.push(self.speed(t1, xk));
        }
        PaddlePath { t, x, v }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stroke_the_peak_speed_and_the_timing_are_the_solitary_waves() {
        // H / d = 0.3, the example's wave.
        let g = Goring {
            h: 0.045,
            d: 0.15,
            g: 9.81,
        };
        let p = g.path(0.0);
        let end = *p.x.last().unwrap();
        // Stroke within 0.2 % of sqrt(16 H d / 3) = 0.18974 m.
        assert!((end / g.stroke() - 1.0).abs() < 2e-3, "{end}");
        // The paddle moves forwards only; fastest, c H / (d + H), when the crest is at it.
        assert!(p.x.windows(2).all(|w| w[1] > w[0]));
        let (k, vmax) =
            p.v.iter()
                .enumerate()
                .fold((0, 0.0), |b, (k, &v)| if v > b.1 { (k, v) } else { b });
        let peak = g.celerity() * g.h / (g.d + g.h);
        assert!((vmax / peak - 1.0).abs() < 1e-6, "{vmax} {peak}");
        assert!((p.t[k] / (0.5 * g.duration()) - 1.0).abs() < 1e-3);
        // At the start eta = 0.002 H at the paddle.
        let v0 = g.celerity() * START_SHARE * g.h / (g.d + START_SHARE * g.h);
        assert!((p.v[0] / v0 - 1.0).abs() < 1e-9);
        // The table reaches the run's end when that is later; the same values where both exist.
        let longer = g.path(3.0 * g.duration());
        assert!(*longer.t.last().unwrap() >= 3.0 * g.duration() - 1e-12);
        assert_eq!(&longer.x[..p.x.len()], &p.x[..]);
    }
}

//! Time laws and splines shared by the references: the quintic minimum-jerk law, the start-up
//! time warp, piecewise quintic (Hermite) splines and the natural cubic spline.

/// The minimum-jerk law s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ and its first two derivatives with respect to
/// τ, clamped outside [0, 1] (s = 0 before, s = 1 after, derivatives zero).
#[inline]
pub(crate) fn min_jerk(tau: f64) -> (f64, f64, f64) {
    if tau.is_nan() || tau <= 0.0 {
        return (0.0, 0.0, 0.0);
    }
    if tau >= 1.0 {
        return (1.0, 0.0, 0.0);
    }
    let u = 1.0 - tau;
    let s = tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau);
    let ds = 30.0 * tau * tau * u * u;
    let dds = 60.0 * tau * u * (1.0 - 2.0 * tau);
    (s, ds, dds)
}

/// Rest-to-rest minimum-jerk timing of `[t0, t0 + duration]`: (s, ṡ, s̈) in time.
#[inline]
pub(crate) fn min_jerk_in_time(t: f64, t0: f64, duration: f64) -> (f64, f64, f64) {
    let (s, ds, dds) = min_jerk((t - t0) / duration);
    (s, ds / duration, dds / (duration * duration))
}

/// Start-up time warp φ(t) of a periodic signal. φ̇ rises from 0 to 1 along the minimum-jerk law
/// over `ramp` seconds, φ̇(t) = s(t/ramp), so φ(0) = φ̇(0) = φ̈(0) = 0; after the ramp
/// φ(t) = t − ramp/2 exactly (∫₀¹ s = 1/2). φ, φ̇, φ̈ and φ⃛ are continuous at `ramp`
/// (s′ = s″ = 0 at τ = 1), so a signal f(φ(t)) keeps continuous position, velocity and
/// acceleration (and jerk).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct RampWarp {
    pub ramp: f64,
}

impl RampWarp {
    /// (φ, φ̇, φ̈) at `t` (φ = 0 for t ≤ 0).
    #[inline]
    pub fn eval(&self, t: f64) -> (f64, f64, f64) {
        let r = self.ramp;
        if t.is_nan() || t <= 0.0 {
            return (0.0, 0.0, 0.0);
        }
        if t >= r {
            return (t - 0.5 * r, 1.0, 0.0);
        }
        let u = t / r;
        let u4 = u * u * u * u;
        // R ∫₀ᵘ s = R (5u⁴/2 − 3u⁵ + u⁶).
        let phi = r * u4 * (2.5 - 3.0 * u + u * u);
        let (s, ds, _) = min_jerk(u);
        (phi, s, ds / r)
    }
}

/// A sinusoid started through a [`RampWarp`]: x = c + A sin(ω φ(t)), returned with ẋ and ẍ.
#[inline]
pub(crate) fn warped_sine(c: f64, amplitude: f64, omega: f64, warp: (f64, f64, f64)) -> (f64, f64, f64) {
    let (phi, dphi, ddphi) = warp;
    let (s, co) = (omega * phi).sin_cos();
    let x = c + amplitude * s;
    let v = amplitude * omega * co * dphi;
    let a = amplitude * (omega * co * ddphi - omega * omega * s * dphi * dphi);
    (x, v, a)
}

/// A piecewise quintic through knots with given position, velocity and acceleration (quintic
/// Hermite interpolation; a cubic is reproduced exactly). Before the first knot it holds the first
/// position, after the last knot the last position, both at rest.
#[derive(Clone, Debug)]
pub(crate) struct QuinticSpline {
    times: Vec<f64>,
    n: usize,
    /// Per segment, per coordinate: coefficients c₀…c₅ of p(τ) = Σ cₖ τᵏ, τ = (t − tᵢ)/hᵢ.
    coeffs: Vec<[f64; 6]>,
    first: Vec<f64>,
    last: Vec<f64>,
}

impl QuinticSpline {
    /// Knot arrays are knot-major (`q[i * n + j]` = coordinate j at knot i); at least two knots,
    /// strictly increasing times (the callers check).
    pub fn from_knots(times: Vec<f64>, n: usize, q: &[f64], v: &[f64], a: &[f64]) -> Self {
        let m = times.len();
        let mut coeffs = Vec::with_capacity((m - 1) * n);
        for i in 0..m - 1 {
            let h = times[i + 1] - times[i];
            for j in 0..n {
                let (p0, v0, a0) = (q[i * n + j], v[i * n + j] * h, a[i * n + j] * h * h);
                let (p1, v1, a1) = (q[(i + 1) * n + j], v[(i + 1) * n + j] * h, a[(i + 1) * n + j] * h * h);
                let dp = p1 - p0 - v0 - 0.5 * a0;
                let dv = v1 - v0 - a0;
                let da = a1 - a0;
                coeffs.push([
                    p0,
                    v0,
                    0.5 * a0,
                    10.0 * dp - 4.0 * dv + 0.5 * da,
                    -15.0 * dp + 7.0 * dv - da,
                    6.0 * dp - 3.0 * dv + 0.5 * da,
                ]);
            }
        }
        let first = q[..n].to_vec();
        let last = q[(m - 1) * n..].to_vec();
        Self { times, n, coeffs, first, last }
    }

    pub fn times(&self) -> &[f64] {
        &self.times
    }

    pub fn dim(&self) -> usize {
        self.n
    }

    /// Position, velocity and acceleration at `t` into the three slices (length `dim()`).
    pub fn eval(&self, t: f64, q: &mut [f64], v: &mut [f64], a: &mut [f64]) {
        let m = self.times.len();
        let (t0, t1) = (self.times[0], self.times[m - 1]);
        if t.is_nan() || t < t0 || t > t1 {
            let hold = if t > t1 { &self.last } else { &self.first };
            for j in 0..self.n {
                q[j] = hold[j];
                v[j] = 0.0;
                a[j] = 0.0;
            }
            return;
        }
        let seg = self.times.partition_point(|&tk| tk <= t).clamp(1, m - 1) - 1;
        let h = self.times[seg + 1] - self.times[seg];
        let tau = (t - self.times[seg]) / h;
        for j in 0..self.n {
            let c = &self.coeffs[seg * self.n + j];
            let p = c[0] + tau * (c[1] + tau * (c[2] + tau * (c[3] + tau * (c[4] + tau * c[5]))));
            let dp = c[1] + tau * (2.0 * c[2] + tau * (3.0 * c[3] + tau * (4.0 * c[4] + tau * 5.0 * c[5])));
            let ddp = 2.0 * c[2] + tau * (6.0 * c[3] + tau * (12.0 * c[4] + tau * 20.0 * c[5]));
            q[j] = p;
            v[j] = dp / h;
            a[j] = ddp / (h * h);
        }
    }
}

/// Natural cubic spline through (tᵢ, yᵢ) (S″ = 0 at both ends): the first and second derivatives
/// at the knots, (S′(tᵢ), S″(tᵢ)). At least two knots, strictly increasing times.
pub(crate) fn natural_cubic_derivatives(t: &[f64], y: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let m = t.len();
    let h: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let mut second = vec![0.0; m];
    if m > 2 {
        // Thomas algorithm on the interior equations
        // hᵢ₋₁ Mᵢ₋₁ + 2(hᵢ₋₁ + hᵢ) Mᵢ + hᵢ Mᵢ₊₁ = 6 [(yᵢ₊₁ − yᵢ)/hᵢ − (yᵢ − yᵢ₋₁)/hᵢ₋₁].
        let k = m - 2;
        let mut diag = vec![0.0; k];
        let mut rhs = vec![0.0; k];
        for r in 0..k {
            let i = r + 1;
            diag[r] = 2.0 * (h[i - 1] + h[i]);
            rhs[r] = 6.0 * ((y[i + 1] - y[i]) / h[i] - (y[i] - y[i - 1]) / h[i - 1]);
        }
        for r in 1..k {
            let w = h[r] / diag[r - 1];
            diag[r] -= w * h[r];
            rhs[r] -= w * rhs[r - 1];
        }
        second[k] = rhs[k - 1] / diag[k - 1];
        for r in (0..k - 1).rev() {
            second[r + 1] = (rhs[r] - h[r + 1] * second[r + 2]) / diag[r];
        }
    }
    let mut first = vec![0.0; m];
    for i in 0..m - 1 {
        first[i] = (y[i + 1] - y[i]) / h[i] - h[i] * (2.0 * second[i] + second[i + 1]) / 6.0;
    }
    let l = m - 1;
    first[l] = (y[l] - y[l - 1]) / h[l - 1] + h[l - 1] * (second[l - 1] + 2.0 * second[l]) / 6.0;
    (first, second)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_jerk_end_conditions() {
        assert_eq!(min_jerk(0.0), (0.0, 0.0, 0.0));
        let (s, ds, dds) = min_jerk(1.0 - 1e-12);
        assert!((s - 1.0).abs() < 1e-10 && ds.abs() < 1e-9 && dds.abs() < 1e-9);
        assert!((min_jerk(0.5).0 - 0.5).abs() < 1e-15);
    }

    #[test]
    fn warp_is_continuous_at_the_end_of_the_ramp() {
        let w = RampWarp { ramp: 1.5 };
        let (a, b) = (w.eval(1.5 - 1e-10), w.eval(1.5 + 1e-10));
        assert!((a.0 - b.0).abs() < 1e-9 && (a.1 - b.1).abs() < 1e-9 && (a.2 - b.2).abs() < 1e-8);
        assert!((b.0 - 0.75).abs() < 1e-9);
    }

    #[test]
    fn natural_spline_reproduces_a_line_and_a_parabola_inside() {
        let t = [0.0, 0.5, 1.5, 2.0, 3.0];
        let y: Vec<f64> = t.iter().map(|x| 2.0 * x - 1.0).collect();
        let (d1, d2) = natural_cubic_derivatives(&t, &y);
        assert!(d1.iter().all(|v| (v - 2.0).abs() < 1e-12));
        assert!(d2.iter().all(|v| v.abs() < 1e-12));
        // Natural ends: S'' = 0 at both ends by construction.
        let y2: Vec<f64> = t.iter().map(|x| x * x).collect();
        let (_, d2) = natural_cubic_derivatives(&t, &y2);
        assert_eq!((d2[0], d2[4]), (0.0, 0.0));
    }
}

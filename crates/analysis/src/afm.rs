//! The AFM cantilever transfer function, paper Appendix A.1, Eq. (30):
//! `G(s) / F(s) = w0^2 / (w0 + s)^2`, a critically damped second-order system
//! (Eqs. 27–29) with natural angular frequency `w0 = sqrt(k_c / m_c)` (Eq. 31).

/// The filter state: two cascaded first-order sections `x1' = w0 (f - x1)`,
/// `g' = w0 (x1 - g)`, whose product is Eq. (30).
///
/// Discretised exactly for an input held constant over each sample interval (zero-order
/// hold, the force a DEM step applies): with `a = exp(-w0 dt)`,
/// `x1 <- a x1 + (1 - a) f` and `g <- a g + w0 dt a x1_old + (1 - a - w0 dt a) f`, which is
/// the matrix exponential of the cascade (a Jordan block), not two separately held
/// sections. A unit step from rest therefore gives `1 - (1 + w0 t) exp(-w0 t)` at every
/// sample to rounding, for any `dt`, also non-uniform.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AfmFilter {
    omega0: f64,
    x1: f64,
    g: f64,
}

impl AfmFilter {
    /// A filter at rest (zero output) with natural angular frequency `omega0` (rad/s).
    pub fn new(omega0: f64) -> Self {
        Self {
            omega0,
            x1: 0.0,
            g: 0.0,
        }
    }

    /// A filter in steady state at `value` (both sections settled), so a constant input
    /// passes unchanged.
    pub fn settled(omega0: f64, value: f64) -> Self {
        Self {
            omega0,
            x1: value,
            g: value,
        }
    }

    /// A filter in the state `(x1, g)` of [`AfmFilter::state`] (resuming a saved run).
    pub fn from_state(omega0: f64, x1: f64, g: f64) -> Self {
        Self { omega0, x1, g }
    }

    /// The state: the first section's output and the apparent force.
    pub fn state(&self) -> (f64, f64) {
        (self.x1, self.g)
    }

    /// Apply input `force` for a time `dt` and return the apparent (measured) force at
    /// the end of the interval.
    #[inline]
    pub fn step(&mut self, force: f64, dt: f64) -> f64 {
        self.step_decayed(force, dt, (-self.omega0 * dt).exp())
    }

    /// [`AfmFilter::step`] with `a = exp(-omega0 dt)` given (computed once
    /// for a run of equal steps).
    #[inline]
    pub fn step_decayed(&mut self, force: f64, dt: f64, a: f64) -> f64 {
        let x = self.omega0 * dt;
        let g = a * self.g + x * a * self.x1 + (1.0 - a - x * a) * force;
        self.x1 = a * self.x1 + (1.0 - a) * force;
        self.g = g;
        g
    }

    /// The current apparent force `g`.
    pub fn output(&self) -> f64 {
        self.g
    }
}

/// Filter a sampled force series `force[k]` at times `times[k]` (s) through Eq. (30).
/// The filter starts settled at `force[0]`; sample `k` is held over `[t_k, t_{k+1})`, so
/// `out[k]` is the apparent force at `t_k` and `out[0] = force[0]`. Lengths beyond the
/// shorter slice are ignored. Non-monotonic times are treated as zero-length steps.
pub fn afm_filter(times: &[f64], force: &[f64], omega0: f64) -> Vec<f64> {
    let n = times.len().min(force.len());
    let mut out = Vec::with_capacity(n);
    if n == 0 {
        return out;
    }
    let mut f = AfmFilter::settled(omega0, force[0]);
    out.push(f.output());
    for k in 1..n {
        out.push(f.step(force[k - 1], (times[k] - times[k - 1]).max(0.0)));
    }
    out
}

/// [`afm_filter`] for uniformly spaced samples `dt` apart.
pub fn afm_filter_uniform(force: &[f64], dt: f64, omega0: f64) -> Vec<f64> {
    let mut out = Vec::with_capacity(force.len());
    if force.is_empty() {
        return out;
    }
    let mut f = AfmFilter::settled(omega0, force[0]);
    out.push(f.output());
    for w in force.windows(2) {
        out.push(f.step(w[0], dt));
    }
    out
}

/// The analytic unit-step response of Eq. (30) from rest: `1 - (1 + w0 t) exp(-w0 t)`.
pub fn step_response(omega0: f64, t: f64) -> f64 {
    if t <= 0.0 {
        return 0.0;
    }
    let x = omega0 * t;
    1.0 - (1.0 + x) * (-x).exp()
}

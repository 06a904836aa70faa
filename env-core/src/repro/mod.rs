//! The paper, reproduced: each analytic result of the paper as a [`Check`], the value the paper
//! prints beside the digest's corrected one (where an erratum applies) and what the simulator's
//! models give, with a pass/fail against a stated tolerance. `python -m wheelgym repro` prints
//! them and writes the report; the Rust tests run them too.
//!
//! The simulator's value is computed from the models the environments run, not from the
//! closed form under test: eigenvalues of the numerical linearization of the nonlinear model,
//! roots of the numerical observability determinant, the heading by integrating (3.2), the
//! inverse model's voltages, the tricycle's Jacobians. Sections so far: §2.1, §2.3–2.4, §3, §4, §5.

use crate::math::Real;

/// One analytic result of the paper, checked.
#[derive(Clone, Debug, PartialEq)]
pub struct Check {
    /// The paper's section, e.g. `"2.4"`.
    pub section: &'static str,
    /// The equations or figure it checks, e.g. `"(2.56)"`.
    pub equation: &'static str,
    /// What is compared.
    pub quantity: String,
    /// What the paper prints (`"—"` where it prints nothing to compare, e.g. only a plot).
    pub paper: String,
    /// The digest's corrected or computed value: the reference.
    pub reference: String,
    /// What the simulator's models give.
    pub simulated: String,
    /// The tolerance the comparison uses.
    pub tolerance: String,
    /// Whether the simulated value is within the tolerance of the reference.
    pub passed: bool,
}

/// The sections [`checks`] knows, in the paper's order.
pub const SECTIONS: [&str; 6] = ["2.1", "2.3", "2.4", "3", "4", "5"];

/// `x` to 7 significant digits.
pub(super) fn num(x: Real) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let decimals = (6 - x.abs().log10().floor() as i32).clamp(0, 12) as usize;
    format!("{x:.decimals$}")
}

fn close(sim: Real, reference: Real, tol: Real) -> bool {
    (sim - reference).abs() <= tol
}

mod drive;
mod gyrowheel;
mod navigation;
mod program;

struct Sink {
    out: Vec<Check>,
    quick: bool,
}

impl Sink {
    #[allow(clippy::too_many_arguments)]
    pub(super) fn value(
        &mut self,
        section: &'static str,
        eq: &'static str,
        q: impl Into<String>,
        paper: Option<Real>,
        reference: Real,
        sim: Real,
        tol: Real,
    ) {
        self.out.push(Check {
            section,
            equation: eq,
            quantity: q.into(),
            paper: paper.map_or("—".into(), num),
            reference: num(reference),
            simulated: num(sim),
            tolerance: format!("± {tol:.1e}"),
            passed: close(sim, reference, tol),
        });
    }

    /// A one-sided check: `sim ≥ least` (a statistic against a claim).
    pub(super) fn at_least(
        &mut self,
        section: &'static str,
        eq: &'static str,
        q: impl Into<String>,
        paper: &str,
        least: Real,
        sim: Real,
    ) {
        self.out.push(Check {
            section,
            equation: eq,
            quantity: q.into(),
            paper: paper.into(),
            reference: format!("≥ {}", num(least)),
            simulated: num(sim),
            tolerance: "at least".into(),
            passed: sim >= least,
        });
    }

    #[allow(clippy::too_many_arguments)]
    pub(super) fn text(
        &mut self,
        section: &'static str,
        eq: &'static str,
        q: impl Into<String>,
        paper: &str,
        reference: &str,
        sim: &str,
    ) {
        self.out.push(Check {
            section,
            equation: eq,
            quantity: q.into(),
            paper: paper.into(),
            reference: reference.into(),
            simulated: sim.into(),
            tolerance: "equal".into(),
            passed: reference == sim,
        });
    }
}

/// Roots in `[lo, hi]` of `f`, by a scan of `n` cells and bisection.
pub(super) fn roots(f: impl Fn(Real) -> Real, lo: Real, hi: Real, n: usize) -> Vec<Real> {
    let mut out = Vec::new();
    let h = (hi - lo) / n as Real;
    for i in 0..n {
        let (mut a, mut b) = (lo + i as Real * h, lo + (i + 1) as Real * h);
        let (mut fa, fb) = (f(a), f(b));
        if fa == 0.0 {
            out.push(a);
            continue;
        }
        if fa * fb > 0.0 {
            continue;
        }
        for _ in 0..200 {
            let m = 0.5 * (a + b);
            let fm = f(m);
            if fa * fm <= 0.0 {
                b = m;
            } else {
                a = m;
                fa = fm;
            }
        }
        out.push(0.5 * (a + b));
    }
    out
}

/// The checks of `section` (every section when None), in the paper's order. `quick` (for CI,
/// well under a minute) runs the statistical and long-run checks shorter: 100 fields instead
/// of 1000 for the beacon mapping, the Lyapunov exponents over 1500 time units instead of
/// 4000, the stability grid at 41 instead of 161 values of α.
pub fn checks(section: Option<&str>, quick: bool) -> Result<Vec<Check>, String> {
    if let Some(sec) = section
        && !SECTIONS.contains(&sec)
    {
        return Err(format!("repro: unknown section {sec:?}; expected one of {}", SECTIONS.join(", ")));
    }
    let mut s = Sink { out: Vec::new(), quick };
    let want = |x: &str| section.is_none_or(|sec| sec == x);
    if want("2.1") {
        drive::tricycle(&mut s);
    }
    if want("2.3") {
        drive::drive(&mut s);
        drive::lyapunov_checks(&mut s);
        drive::attractors(&mut s);
        drive::reduced(&mut s);
        drive::bifurcation(&mut s);
    }
    if want("2.4") {
        drive::ruler(&mut s);
    }
    if want("3") {
        program::program(&mut s);
        program::voltage_tables(&mut s);
        program::feed_forward(&mut s);
    }
    if want("4") {
        navigation::navigation(&mut s);
        navigation::estimation(&mut s);
        navigation::ruler_law(&mut s);
    }
    if want("5") {
        gyrowheel::gyrowheel(&mut s);
        gyrowheel::longitudinal(&mut s);
        gyrowheel::steady_speed(&mut s);
        gyrowheel::nonlinear(&mut s);
        gyrowheel::first_condition(&mut s);
    }
    Ok(s.out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_check_passes() {
        let all = checks(None, true).unwrap();
        assert!(all.len() > 30, "{}", all.len());
        for c in &all {
            assert!(c.passed, "{c:?}");
        }
        for sec in SECTIONS {
            assert!(all.iter().any(|c| c.section == sec), "{sec}");
        }
        // The full run has the same checks, longer.
        let full = checks(None, false).unwrap();
        assert_eq!(full.len(), all.len() + 2, "the full run adds ω = 2 rad/s to the nonlinear gyrowheel");
        assert!(all.len() >= 125, "{}", all.len());
        for c in &full {
            assert!(c.passed, "full: {c:?}");
        }
        assert!(checks(Some("9"), true).is_err());
        assert!(checks(Some("2.4"), true).unwrap().iter().all(|c| c.section == "2.4"));
    }
}

//! Artificial viscosity in the signal-velocity form (Monaghan 1997; P12 Sec. 4), the
//! Cullen & Dehnen (2010) and Morris & Monaghan (1997) switches with the Balsara (1995)
//! limiter, and the artificial conductivity of Price (2008).

use super::{HydroOptions, Switch};

/// Viscous pressure term `Pi_ij = -alpha v_sig w / rho_bar` for approaching pairs (`w < 0`),
/// with `v_sig = (c_i + c_j)/2 - beta w`   (Monaghan 1997, eq. 4.7; P12 eqs. 101-103);
/// `inv_rho_bar = 1 / rho_bar` (one division per pair serves all its terms).
#[inline(always)]
pub fn viscous_pi(alpha: f64, beta: f64, c_i: f64, c_j: f64, w: f64, inv_rho_bar: f64) -> f64 {
    let v_sig = 0.5 * (c_i + c_j) - beta * w;
    let pi = -alpha * v_sig * w * inv_rho_bar;
    // approaching pairs only (a choice, not a branch: the sign of w is hard to predict)
    if w < 0.0 {
        pi
    } else {
        0.0
    }
}

// v_sig^u = sqrt(|P_i - P_j| / rho_bar) (Price 2008, eq. 32), + |v_ij . rhat| with
// `conduction_velocity` (the shear-flow term of Price et al. 2018, PASA 35, e031, and SPHENIX)
/// Conduction signal speed of a pair with approach speed `w = v_ij . rhat` (`inv_rho_bar =
/// 1 / rho_bar`).
#[inline(always)]
pub fn conduction_speed(o: &HydroOptions, p_i: f64, p_j: f64, inv_rho_bar: f64, w: f64) -> f64 {
    let v = ((p_i - p_j).abs() * inv_rho_bar).sqrt();
    if o.conduction_velocity {
        v + w.abs()
    } else {
        v
    }
}

// alpha_u,ij = alpha_u (1 - alpha_ij / alpha_max): no conduction where the viscosity is at its
// ceiling   (after SPHENIX, Borrow et al. 2022, which limits by the neighbours' largest alpha;
// per pair here, so that the exchange stays antisymmetric and conserves energy)
/// Factor of the conductivity of a pair whose viscosity parameter is `alpha` (1 without the
/// limiter).
#[inline(always)]
pub fn conduction_limit(o: &HydroOptions, alpha: f64) -> f64 {
    if !o.conduction_limiter || o.alpha_max <= 0.0 {
        return 1.0;
    }
    (1.0 - alpha / o.alpha_max).max(0.0)
}

/// Balsara (1995) limiter `f = |div v| / (|div v| + |curl v| + 1e-4 c / h_M)`.
#[inline(always)]
pub fn balsara(div_v: f64, curl_v: f64, c: f64, h: f64) -> f64 {
    let d = div_v.abs();
    d / (d + curl_v + 1e-4 * c / (0.5 * h) + 1e-300)
}

// d alpha/dt = -(alpha - alpha_min) / tau + max(-div v, 0) (alpha_max - alpha),
// tau = h_M / (sigma c)   (Morris & Monaghan 1997, eqs. 12-13)
/// Rate of change of the viscosity parameter of one particle.
#[inline(always)]
pub fn switch_rate(o: &HydroOptions, alpha: f64, div_v: f64, c: f64, h: f64) -> f64 {
    if o.switch != Switch::MorrisMonaghan {
        return 0.0;
    }
    let tau = 0.5 * h / (o.switch_decay * c.max(1e-300));
    -(alpha - o.alpha_min) / tau + (-div_v).max(0.0) * (o.alpha_max - alpha)
}

/// alpha after a kick of `dt` at the rate `dalpha`, within `[alpha_min, alpha_max]`: only the
/// Morris & Monaghan switch moves alpha with the kicks (Cullen & Dehnen's is set where the
/// densities are computed, a constant alpha not at all).
#[inline(always)]
pub fn kicked_alpha(o: &HydroOptions, alpha: f64, dalpha: f64, dt: f64) -> f64 {
    if o.switch != Switch::MorrisMonaghan {
        return alpha;
    }
    (alpha + dt * dalpha).clamp(o.alpha_min, o.alpha_max)
}

// alpha_loc = alpha_max S / (c^2 + S), S = xi h^2 max(-d(div v)/dt, 0) where div v < 0, h the
// support radius, xi = (div v)^2 / ((div v)^2 + |curl v|^2) against shear   (Cullen & Dehnen 2010,
// with c for their v_sig, a Balsara-type xi for their eq. 18, and d(div v)/dt from the change of
// div v over the particle's last step as in SPHENIX: Borrow et al. 2022)
/// The viscosity a particle needs now: large only where the flow converges faster and faster
/// (ahead of a shock), not where it merely converges (adiabatic compression) or shears.
#[inline(always)]
pub fn cullen_dehnen_target(
    o: &HydroOptions,
    div_v: f64,
    curl_v: f64,
    div_v_rate: f64,
    c: f64,
    h: f64,
) -> f64 {
    if div_v >= 0.0 || div_v_rate >= 0.0 {
        return 0.0;
    }
    let xi = div_v * div_v / (div_v * div_v + curl_v * curl_v);
    let s = xi * h * h * (-div_v_rate);
    o.alpha_max * s / (c * c + s)
}

// alpha = alpha_loc if alpha_loc > alpha, else d alpha/dt = -(alpha - alpha_loc) / tau with
// tau = h_M / (sigma c), integrated implicitly: alpha' = (alpha + x alpha_loc) / (1 + x),
// x = dt / tau   (Cullen & Dehnen 2010; implicit decay as in SPHENIX; tau as in Phantom,
// Price et al. 2018, PASA 35, e031)
/// The viscosity parameter after a step `dt`: an instant rise to the target, else a decay
/// towards it that is stable for any step; never below `alpha_min`.
#[inline(always)]
pub fn cullen_dehnen_update(
    o: &HydroOptions,
    alpha: f64,
    target: f64,
    c: f64,
    h: f64,
    dt: f64,
) -> f64 {
    let next = if target > alpha {
        target
    } else {
        let x = dt * o.switch_decay * c / (0.5 * h);
        (alpha + x * target) / (1.0 + x)
    };
    next.clamp(o.alpha_min, o.alpha_max)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cd() -> HydroOptions {
        HydroOptions::default()
    }

    #[test]
    fn cullen_dehnen_target_needs_a_steepening_convergent_flow() {
        let o = cd();
        // converging faster and faster: a target between 0 and alpha_max
        let t = cullen_dehnen_target(&o, -1.0, 0.0, -10.0, 1.0, 0.1);
        // S = h^2 |rate| = 0.1, alpha_loc = S / (c^2 + S)
        assert!((t - 0.1 / 1.1).abs() < 1e-15, "{t}");
        // steady convergence, expansion, or a slowing convergence: none
        assert_eq!(cullen_dehnen_target(&o, -1.0, 0.0, 0.0, 1.0, 0.1), 0.0);
        assert_eq!(cullen_dehnen_target(&o, 1.0, 0.0, -10.0, 1.0, 0.1), 0.0);
        assert_eq!(cullen_dehnen_target(&o, -1.0, 0.0, 10.0, 1.0, 0.1), 0.0);
        // shear (|curl v| >> |div v|) limits it: xi = 1 / (1 + 100)
        let sheared = cullen_dehnen_target(&o, -1.0, 10.0, -10.0, 1.0, 0.1);
        let s = 0.1 / 101.0;
        assert!((sheared - s / (1.0 + s)).abs() < 1e-15, "{sheared}");
        // cold gas: the full alpha_max
        assert!((cullen_dehnen_target(&o, -1.0, 0.0, -10.0, 0.0, 0.1) - o.alpha_max).abs() < 1e-15);
    }

    #[test]
    fn cullen_dehnen_rises_at_once_and_decays_on_tau() {
        let o = cd();
        assert_eq!(cullen_dehnen_update(&o, 0.1, 0.7, 1.0, 0.2, 1e-3), 0.7);
        // decay: tau = h_M / (sigma c) = 0.1 / 0.1 = 1; after dt = tau, (a + x t) / (1 + x)
        let a = cullen_dehnen_update(&o, 0.8, 0.2, 1.0, 0.2, 1.0);
        assert!((a - 0.5).abs() < 1e-15, "{a}");
        // any step stays between the target and the old value (stable for long steps)
        let long = cullen_dehnen_update(&o, 0.8, 0.2, 1.0, 0.2, 1e6);
        assert!(long > 0.2 && long < 0.2 + 1e-5, "{long}");
        // never below alpha_min
        let floor = HydroOptions { alpha_min: 0.05, ..cd() };
        assert_eq!(cullen_dehnen_update(&floor, 0.06, 0.0, 1.0, 0.2, 1e6), 0.05);
    }

    #[test]
    fn conduction_limit_turns_conduction_down_with_viscosity() {
        let o = cd();
        assert_eq!(conduction_limit(&o, 0.0), 1.0);
        assert_eq!(conduction_limit(&o, 0.25 * o.alpha_max), 0.75);
        assert_eq!(conduction_limit(&o, o.alpha_max), 0.0);
        let off = HydroOptions { conduction_limiter: false, ..cd() };
        assert_eq!(conduction_limit(&off, o.alpha_max), 1.0);
    }

    #[test]
    fn switch_names_round_trip() {
        for s in [Switch::CullenDehnen, Switch::MorrisMonaghan, Switch::Constant] {
            assert_eq!(Switch::from_name(s.name()).unwrap(), s);
        }
        let e = Switch::from_name("balsara").unwrap_err().to_string();
        assert!(e.contains("switch") && e.contains("balsara"), "{e}");
    }
}

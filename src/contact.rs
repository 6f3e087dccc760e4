//! The contact law: a small pure kernel, geometry and history in, force and torques out.
//!
//! Linear spring-dashpot normal force with a Cundall-Strack tangential spring and Coulomb
//! friction (SPEC section 2), with LAMMPS `pair_style gran/hooke/history` semantics exactly
//! (REFERENCE.md): the spring is first advanced by v_t dt, then projected onto the tangent
//! plane (no rescale of its length); the Coulomb limit is mu |F_n| with the total normal force
//! including damping (so it also applies while F_n is attractive); on sliding the spring is
//! reset to xi = -(F_t + gamma_t v_t)/k_t scaled onto the cone; the torque arm is d/2.
//! The arithmetic follows LAMMPS's operation order so that cross-checks agree to round-off.
//! Dampings here are physical (not multiplied by m_eff as LAMMPS's parameters are).

/// Material parameters of the contact law (all dimensionless, SPEC section 1).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactLaw {
    pub kn: f64,
    pub kt: f64,
    pub gamma_n: f64,
    pub gamma_t: f64,
    pub mu: f64,
}

impl Default for ContactLaw {
    /// The paper's values: unit stiffness and damping, mu = 2.
    fn default() -> Self {
        ContactLaw {
            kn: 1.0,
            kt: 1.0,
            gamma_n: 1.0,
            gamma_t: 1.0,
            mu: 2.0,
        }
    }
}

impl ContactLaw {
    /// mu = 0 is the frictionless limit: no tangential spring, no rotation.
    pub fn is_frictionless(&self) -> bool {
        self.mu == 0.0
    }

    pub fn validate(&self) -> crate::Result<()> {
        for (name, v) in [
            ("kn", self.kn),
            ("kt", self.kt),
            ("gamma_n", self.gamma_n),
            ("gamma_t", self.gamma_t),
            ("mu", self.mu),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(crate::Error::invalid(name, v, "must be finite and >= 0"));
            }
        }
        if self.kn == 0.0 {
            return Err(crate::Error::invalid("kn", self.kn, "must be > 0"));
        }
        Ok(())
    }
}

/// Geometry and kinematics of one pair i-j at the current step.
#[derive(Clone, Copy, Debug)]
pub struct PairInput {
    /// r_i - r_j (minimum image, Lees-Edwards shifted).
    pub dx: f64,
    pub dy: f64,
    /// v_i - v_j (j's image velocity).
    pub dvx: f64,
    pub dvy: f64,
    pub omega_i: f64,
    pub omega_j: f64,
    pub radius_i: f64,
    pub radius_j: f64,
}

/// What the kernel returns for one touching pair.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairOutput {
    /// Force on i (the force on j is its negative).
    pub fx: f64,
    pub fy: f64,
    /// z torques on i and j (same sign: tau = -a (n x F_t), SPEC section 2).
    pub torque_i: f64,
    pub torque_j: f64,
    pub touching: bool,
    /// The Coulomb rescale acted this step.
    pub sliding: bool,
}

/// Frictional contact (gran/hooke/history). `spring` is the tangential history xi of the pair
/// oriented as i-j; it is advanced only when `advance_history` (false in the initial force
/// evaluation, like LAMMPS's setup) and reset to zero when the disks do not touch.
///
/// Bit for bit the arithmetic of [`frictional_reference`] (LAMMPS's operation order), in a
/// form without data-dependent branches after the touching test: |xi| (LAMMPS `shrmag`) is
/// only ever compared with zero, and sqrt(s) == 0 exactly when s == 0 (s >= 0 or NaN), so no
/// square root is taken for it; the Coulomb rescale is computed always and selected, so the
/// unpredictable sliding/sticking branch becomes conditional moves. Selecting the same IEEE
/// results changes no bit (tests/optimised.rs compares the two over sheared runs).
#[inline(always)]
pub fn frictional(
    law: &ContactLaw,
    p: &PairInput,
    spring: &mut [f64; 2],
    dt: f64,
    advance_history: bool,
) -> PairOutput {
    let rsq = p.dx * p.dx + p.dy * p.dy;
    let radsum = p.radius_i + p.radius_j;
    if rsq >= radsum * radsum {
        *spring = [0.0, 0.0];
        return PairOutput::default();
    }
    let r = rsq.sqrt();
    let rinv = 1.0 / r;
    let rsqinv = 1.0 / rsq;
    let vnnr = p.dvx * p.dx + p.dvy * p.dy;
    let vt1 = p.dvx - p.dx * vnnr * rsqinv;
    let vt2 = p.dvy - p.dy * vnnr * rsqinv;
    let wr3 = (p.radius_i * p.omega_i + p.radius_j * p.omega_j) * rinv;
    let damp = law.gamma_n * vnnr * rsqinv;
    let ccel = law.kn * (radsum - r) * rinv - damp;
    let vtr1 = vt1 + p.dy * wr3;
    let vtr2 = vt2 - p.dx * wr3;
    let (mut s0, mut s1) = (spring[0], spring[1]);
    if advance_history {
        s0 += vtr1 * dt;
        s1 += vtr2 * dt;
    }
    let shr2 = s0 * s0 + s1 * s1;
    let rsht = (s0 * p.dx + s1 * p.dy) * rsqinv;
    if advance_history {
        s0 -= rsht * p.dx;
        s1 -= rsht * p.dy;
    }
    let fs1 = -(law.kt * s0 + law.gamma_t * vtr1);
    let fs2 = -(law.kt * s1 + law.gamma_t * vtr2);
    let fs = (fs1 * fs1 + fs2 * fs2).sqrt();
    let fnorm = law.mu * (ccel * r).abs();
    let sliding = fs > fnorm;
    let has_spring = shr2 != 0.0;
    let scale = fnorm / fs;
    let g1 = law.gamma_t * vtr1 / law.kt;
    let g2 = law.gamma_t * vtr2 / law.kt;
    let rescale = sliding & has_spring;
    spring[0] = if rescale { scale * (s0 + g1) - g1 } else { s0 };
    spring[1] = if rescale { scale * (s1 + g2) - g2 } else { s1 };
    let fs1 = if rescale { fs1 * scale } else if sliding { 0.0 } else { fs1 };
    let fs2 = if rescale { fs2 * scale } else if sliding { 0.0 } else { fs2 };
    let tor3 = rinv * (p.dx * fs2 - p.dy * fs1);
    PairOutput {
        fx: p.dx * ccel + fs1,
        fy: p.dy * ccel + fs2,
        torque_i: -p.radius_i * tor3,
        torque_j: -p.radius_j * tor3,
        touching: true,
        sliding,
    }
}

/// The straightforward form of [`frictional`], kept as the reference the optimised kernel is
/// tested against bit for bit (tests/optimised.rs): LAMMPS's operation order, with branches.
///
/// Frictional contact (gran/hooke/history). `spring` is the tangential history xi of the pair
/// oriented as i-j; it is advanced only when `advance_history` (false in the initial force
/// evaluation, like LAMMPS's setup) and reset to zero when the disks do not touch.
#[inline]
pub fn frictional_reference(
    law: &ContactLaw,
    p: &PairInput,
    spring: &mut [f64; 2],
    dt: f64,
    advance_history: bool,
) -> PairOutput {
    let rsq = p.dx * p.dx + p.dy * p.dy;
    let radsum = p.radius_i + p.radius_j;
    if rsq >= radsum * radsum {
        *spring = [0.0, 0.0];
        return PairOutput::default();
    }
    let r = rsq.sqrt();
    let rinv = 1.0 / r;
    let rsqinv = 1.0 / rsq;
    // relative velocity, normal and tangential parts (with the unnormalised r_ij as LAMMPS)
    let vnnr = p.dvx * p.dx + p.dvy * p.dy;
    let vt1 = p.dvx - p.dx * vnnr * rsqinv;
    let vt2 = p.dvy - p.dy * vnnr * rsqinv;
    let wr3 = (p.radius_i * p.omega_i + p.radius_j * p.omega_j) * rinv;
    // normal force: k delta - gamma_n v_n, along n (SPEC 2)
    let damp = law.gamma_n * vnnr * rsqinv;
    let ccel = law.kn * (radsum - r) * rinv - damp;
    // contact-point velocity including rotation: v_t + n x (a_i w_i + a_j w_j)
    let vtr1 = vt1 + p.dy * wr3;
    let vtr2 = vt2 - p.dx * wr3;
    if advance_history {
        spring[0] += vtr1 * dt;
        spring[1] += vtr2 * dt;
    }
    let shrmag = (spring[0] * spring[0] + spring[1] * spring[1]).sqrt();
    // keep the spring in the tangent plane (projection, length not restored)
    let rsht = (spring[0] * p.dx + spring[1] * p.dy) * rsqinv;
    if advance_history {
        spring[0] -= rsht * p.dx;
        spring[1] -= rsht * p.dy;
    }
    let mut fs1 = -(law.kt * spring[0] + law.gamma_t * vtr1);
    let mut fs2 = -(law.kt * spring[1] + law.gamma_t * vtr2);
    // Coulomb cone |F_t| <= mu |F_n|, F_n including damping
    let fs = (fs1 * fs1 + fs2 * fs2).sqrt();
    let fnorm = law.mu * (ccel * r).abs();
    let mut sliding = false;
    if fs > fnorm {
        sliding = true;
        if shrmag != 0.0 {
            let scale = fnorm / fs;
            let g1 = law.gamma_t * vtr1 / law.kt;
            let g2 = law.gamma_t * vtr2 / law.kt;
            spring[0] = scale * (spring[0] + g1) - g1;
            spring[1] = scale * (spring[1] + g2) - g2;
            fs1 *= scale;
            fs2 *= scale;
        } else {
            fs1 = 0.0;
            fs2 = 0.0;
        }
    }
    let tor3 = rinv * (p.dx * fs2 - p.dy * fs1);
    PairOutput {
        fx: p.dx * ccel + fs1,
        fy: p.dy * ccel + fs2,
        torque_i: -p.radius_i * tor3,
        torque_j: -p.radius_j * tor3,
        touching: true,
        sliding,
    }
}

/// Frictionless contact (mu = 0): the normal spring-dashpot alone, no history, no torque.
#[inline(always)]
pub fn frictionless(law: &ContactLaw, p: &PairInput) -> PairOutput {
    let rsq = p.dx * p.dx + p.dy * p.dy;
    let radsum = p.radius_i + p.radius_j;
    if rsq >= radsum * radsum {
        return PairOutput::default();
    }
    let r = rsq.sqrt();
    let rinv = 1.0 / r;
    let rsqinv = 1.0 / rsq;
    let vnnr = p.dvx * p.dx + p.dvy * p.dy;
    let damp = law.gamma_n * vnnr * rsqinv;
    let ccel = law.kn * (radsum - r) * rinv - damp;
    PairOutput {
        fx: p.dx * ccel,
        fy: p.dy * ccel,
        touching: true,
        ..Default::default()
    }
}

/// Elastic energy of a contact, 1/2 k_n delta^2 + 1/2 k_t |xi|^2 (for energy checks).
pub fn elastic_energy(law: &ContactLaw, overlap: f64, spring: [f64; 2]) -> f64 {
    0.5 * law.kn * overlap * overlap + 0.5 * law.kt * (spring[0] * spring[0] + spring[1] * spring[1])
}

//! Periodic images and the Lees-Edwards (sliding-brick) boundary (SPEC section 3 and 7).
//!
//! This module alone knows how images are placed: the image of a particle at y + L_y sits at
//! x + offset with velocity v_x + gamma_dot L_y, where offset = gamma L_y is the accumulated
//! strain offset. Everyone else asks it for image shifts and wrapped coordinates.
//!
//! Between neighbour-list builds particle coordinates are left unwrapped and the offset keeps
//! growing without the modulo, so a pair's image code (n_x, n_y) fixed at the build stays
//! valid and every displacement is continuous in time. [`LeesEdwards::wrap_all`] and
//! [`LeesEdwards::wrap_offset`] are called only at a build.

/// A rectangular box [0, L_x) x [0, L_y), periodic in both directions, whose y images slide.
#[derive(Clone, Debug, PartialEq)]
pub struct LeesEdwards {
    pub lx: f64,
    pub ly: f64,
    /// x shift of the image at y + L_y (gamma L_y, not reduced mod L_x between builds).
    pub offset: f64,
    /// Imposed strain rate gamma_dot; the streaming profile is u_x = gamma_dot (y - y_lo), y_lo = 0.
    pub shear_rate: f64,
    /// Periodic in y? The wall geometry (stress-controlled runs) is periodic in x only.
    pub periodic_y: bool,
}

/// Which image of particle j a pair uses: r_j + n_x (L_x, 0) + n_y (offset, L_y).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Image {
    pub nx: i32,
    pub ny: i32,
}

impl LeesEdwards {
    pub fn new(lx: f64, ly: f64, shear_rate: f64) -> Self {
        LeesEdwards {
            lx,
            ly,
            offset: 0.0,
            shear_rate,
            periodic_y: true,
        }
    }

    /// Advance the strain offset by one time step.
    #[inline]
    pub fn advance(&mut self, dt: f64) {
        self.offset += self.shear_rate * self.ly * dt;
    }

    /// Accumulated strain gamma = offset / L_y.
    pub fn strain(&self) -> f64 {
        self.offset / self.ly
    }

    /// The strain since the box offset was `offset0`, dgamma = (offset - offset0) / L_y (of
    /// the displacement criteria in [`crate::neighbours`]).
    #[inline]
    pub fn strain_since(&self, offset0: f64) -> f64 {
        (self.offset - offset0) / self.ly
    }

    /// The streaming velocity u_x(y) = gamma_dot (y - y_lo) (as LAMMPS `compute temp/deform`).
    #[inline]
    pub fn streaming_vx(&self, y: f64) -> f64 {
        self.shear_rate * y
    }

    /// x and y shift of the image `im` of a particle, at the current offset.
    #[inline]
    pub fn shift(&self, im: Image) -> (f64, f64) {
        self.shift_of(im.nx as f64, im.ny as f64)
    }

    /// [`LeesEdwards::shift`] of the image numbers as the pair list stores them, f64 (small
    /// integers, exactly those of the [`Image`]): the same bits without a conversion, which
    /// measurements over every pair would otherwise pay twice a pair.
    #[inline]
    pub fn shift_of(&self, nx: f64, ny: f64) -> (f64, f64) {
        (nx * self.lx + ny * self.offset, ny * self.ly)
    }

    /// Velocity shift of the image `im`: the Lees-Edwards velocity jump.
    #[inline]
    pub fn velocity_shift(&self, im: Image) -> f64 {
        im.ny as f64 * self.shear_rate * self.ly
    }

    /// The image of j nearest to i for the raw difference (dx, dy) = r_i - r_j.
    pub fn nearest_image(&self, dx: f64, dy: f64) -> Image {
        let ny = if self.periodic_y {
            (dy / self.ly).round() as i32
        } else {
            0
        };
        let dx_sheared = dx - ny as f64 * self.offset;
        let nx = (dx_sheared / self.lx).round() as i32;
        Image { nx, ny }
    }

    /// Minimum-image displacement r_i - r_j and relative velocity shift of j's image.
    pub fn minimum_image(&self, dx: f64, dy: f64) -> (f64, f64, Image) {
        let im = self.nearest_image(dx, dy);
        let (sx, sy) = self.shift(im);
        (dx - sx, dy - sy, im)
    }

    /// Put one particle back into the primary box, shifting x and v_x when it crosses y.
    pub fn wrap(&self, x: &mut f64, y: &mut f64, vx: &mut f64) {
        if self.periodic_y {
            let ny = (*y / self.ly).floor();
            if ny != 0.0 {
                *y -= ny * self.ly;
                *x -= ny * self.offset;
                *vx -= ny * self.shear_rate * self.ly;
                // floor can leave y == ly by round-off
                if *y >= self.ly {
                    *y -= self.ly;
                    *x -= self.offset;
                    *vx -= self.shear_rate * self.ly;
                }
            }
        }
        let nx = (*x / self.lx).floor();
        if nx != 0.0 {
            *x -= nx * self.lx;
            if *x >= self.lx {
                *x -= self.lx;
            }
        }
    }

    /// Wrap every particle (called at a neighbour-list build only).
    pub fn wrap_all(&self, x: &mut [f64], y: &mut [f64], vx: &mut [f64]) {
        for i in 0..x.len() {
            self.wrap(&mut x[i], &mut y[i], &mut vx[i]);
        }
    }

    /// Reduce the offset into [0, L_x) (called at a build, after wrapping the particles).
    pub fn wrap_offset(&mut self) {
        self.offset = self.offset.rem_euclid(self.lx);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn image_across_top_is_shifted_by_offset() {
        let mut b = LeesEdwards::new(10.0, 10.0, 0.1);
        b.offset = 3.0;
        // i near the top, j near the bottom: j's image above sits at x_j + 3
        let (dx, dy, im) = b.minimum_image(5.0 - 2.0, 9.8 - 0.1);
        assert_eq!(im, Image { nx: 0, ny: 1 });
        assert!((dx - 0.0).abs() < 1e-12 && (dy + 0.3).abs() < 1e-12);
        assert_eq!(b.velocity_shift(im), 1.0);
    }

    #[test]
    fn wrap_crossing_top_subtracts_offset_and_velocity_jump() {
        let mut b = LeesEdwards::new(10.0, 10.0, 0.1);
        b.offset = 3.0;
        let (mut x, mut y, mut vx) = (1.0, 10.5, 2.0);
        b.wrap(&mut x, &mut y, &mut vx);
        assert!((y - 0.5).abs() < 1e-12);
        assert!((x - 8.0).abs() < 1e-12); // 1 - 3 + 10
        assert!((vx - 1.0).abs() < 1e-12);
    }
}

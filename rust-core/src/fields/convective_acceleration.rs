//! Convective part of the fluid's material derivative, (u . grad) u, for the virtual-mass force.
//!
//! The virtual-mass force reads Du/Dt = du/dt + (u . grad) u at the particles. Both parts are
//! computed here in one pass over the cells and one over the faces, instead of the half dozen
//! temporary fields of `fvc::ddt(u) + fvc::div(phi_u, u) - fvc::div(phi_u) u`: du/dt as the
//! `Euler` scheme's (u - u_old) / dt, or handed in by the caller for any other ddt scheme.
//!
//! Finite-volume form, for cell P with volume V_P and the faces f of P (outward flux F_f):
//!
//! (u . grad) u |_P = (1 / V_P) sum_f F_f (u_f - u_P),
//!
//! which is `div(F u) - u div(F)` with Gauss linear interpolation. F_f = phi_f / alpha_f is the
//! interstitial volume flux (phi is the superficial flux alpha_f u . S_f that the continuity
//! equation carries, m^3/s), and u_f, alpha_f are linear face interpolates. Subtracting
//! u_P div(F) removes the continuity error of the interstitial flux, so a uniform u gives exactly
//! zero whatever F is.

use crate::error::{check_finite, check_finite3, check_len, CouplingError, Result};
use crate::mesh::check_positive;

/// Face addressing and linear-interpolation weights of this rank's mesh.
///
/// Internal face f joins owner P and neighbour N, with face value x_f = w_f x_P + (1 - w_f) x_N.
/// Boundary face b belongs to cell P and has face value x_b = w_b x_P + (1 - w_b) x_B, where
/// x_B is the patch value: w_b = 0 on a plain patch (the patch value is the face value) and the
/// patch's own weight on a coupled one (processor, cyclic), where x_B is the neighbour cell's
/// value.
#[derive(Debug, Clone, Copy)]
pub struct FaceInterpolation<'a> {
    /// Owner cell of each internal face.
    pub owner: &'a [i32],
    /// Neighbour cell of each internal face.
    pub neighbour: &'a [i32],
    /// Owner weight w_f of each internal face, in [0, 1].
    pub weights: &'a [f64],
    /// Cell of each boundary face (all patches, in patch order).
    pub boundary_cells: &'a [i32],
    /// Owner weight w_b of each boundary face, in [0, 1] (0 on a plain patch).
    pub boundary_weights: &'a [f64],
    /// Cell volumes V_c, m^3 (> 0).
    pub cell_volumes: &'a [f64],
}

/// A cell field and its boundary (patch) values.
#[derive(Debug, Clone, Copy)]
pub struct CellAndBoundary<'a, T> {
    /// One value per cell (for a face flux: per internal face).
    pub cells: &'a [T],
    /// One value per boundary face, in the order of [`FaceInterpolation::boundary_cells`].
    pub boundary: &'a [T],
}

/// The time derivative du/dt that the convective part is added to.
#[derive(Debug, Clone, Copy)]
pub enum TimeDerivative<'a> {
    /// The output already holds du/dt (the caller's own ddt scheme).
    Given,
    /// First-order backward difference (u - u_old) / dt, with the velocity of the previous time
    /// step u_old (m/s) and 1/dt (1/s): OpenFOAM's `Euler` ddt scheme.
    Euler {
        /// u of the previous time step, one vector per cell, m/s.
        old_velocity: &'a [[f64; 3]],
        /// 1 / dt, 1/s (finite, >= 0).
        inverse_time_step: f64,
    },
}

/// The face addressing of a static mesh, checked and copied once; then Du/Dt per time step.
#[derive(Debug, Clone)]
pub struct ConvectiveAcceleration {
    faces: Vec<[u32; 2]>,
    weights: Vec<f64>,
    boundary_cells: Vec<u32>,
    boundary_weights: Vec<f64>,
    inverse_volumes: Vec<f64>,
}

impl ConvectiveAcceleration {
    /// Checks the addressing (every face cell on the mesh, weights in [0, 1], volumes > 0)
    /// and keeps a copy.
    ///
    /// # Errors
    /// [`CouplingError::LengthMismatch`], [`CouplingError::InvalidFace`] (a face cell outside the
    /// mesh, or an internal face joining a cell to itself; boundary faces are numbered after the
    /// internal ones), [`CouplingError::InvalidValue`] / [`CouplingError::NonFinite`].
    pub fn new(mesh: &FaceInterpolation) -> Result<Self> {
        let n_faces = mesh.owner.len();
        let n_cells = mesh.cell_volumes.len();
        check_len("neighbour", n_faces, mesh.neighbour.len())?;
        check_len("weights", n_faces, mesh.weights.len())?;
        check_len(
            "boundary_weights",
            mesh.boundary_cells.len(),
            mesh.boundary_weights.len(),
        )?;
        check_positive("cell_volumes", mesh.cell_volumes)?;
        check_unit_interval("weights", mesh.weights)?;
        check_unit_interval("boundary_weights", mesh.boundary_weights)?;
        let cell = |c: i32| u32::try_from(c).ok().filter(|&c| (c as usize) < n_cells);
        let faces = (0..n_faces)
            .map(|face| {
                let (o, n) = (mesh.owner[face], mesh.neighbour[face]);
                match (cell(o), cell(n)) {
                    (Some(p), Some(q)) if p != q => Ok([p, q]),
                    _ => Err(CouplingError::InvalidFace {
                        face,
                        owner: i64::from(o),
                        neighbour: i64::from(n),
                        n_cells,
                    }),
                }
            })
            .collect::<Result<Vec<_>>>()?;
        let boundary_cells = mesh
            .boundary_cells
            .iter()
            .enumerate()
            .map(|(b, &c)| {
                cell(c).ok_or(CouplingError::InvalidFace {
                    face: n_faces + b,
                    owner: i64::from(c),
                    neighbour: -1,
                    n_cells,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Self {
            faces,
            weights: mesh.weights.to_vec(),
            boundary_cells,
            boundary_weights: mesh.boundary_weights.to_vec(),
            inverse_volumes: mesh.cell_volumes.iter().map(|v| 1.0 / v).collect(),
        })
    }

    /// Number of cells.
    #[must_use]
    pub fn n_cells(&self) -> usize {
        self.inverse_volumes.len()
    }

    /// Du/Dt = du/dt + (u . grad) u of each cell into `acceleration`, m/s^2.
    ///
    /// `phi`: superficial volume flux of each face (internal faces owner to neighbour, boundary
    /// faces outward), m^3/s; `alpha`: fluid fraction (> 0); `u`: interstitial fluid velocity,
    /// m/s. One pass over the faces, no allocation.
    ///
    /// # Errors
    /// [`CouplingError::LengthMismatch`], [`CouplingError::InvalidValue`] (a fluid fraction
    /// `<= 0`, a negative 1/dt), [`CouplingError::NonFinite`] for NaN/Inf in any input (then
    /// `acceleration` is left unchanged) or in the result.
    pub fn compute(
        &self,
        phi: CellAndBoundary<f64>,
        alpha: CellAndBoundary<f64>,
        u: CellAndBoundary<[f64; 3]>,
        time_derivative: TimeDerivative,
        acceleration: &mut [[f64; 3]],
    ) -> Result<()> {
        let n_cells = self.n_cells();
        let n_boundary = self.boundary_cells.len();
        check_len("phi", self.faces.len(), phi.cells.len())?;
        check_len("phi boundary", n_boundary, phi.boundary.len())?;
        check_len("alpha", n_cells, alpha.cells.len())?;
        check_len("alpha boundary", n_boundary, alpha.boundary.len())?;
        check_len("u", n_cells, u.cells.len())?;
        check_len("u boundary", n_boundary, u.boundary.len())?;
        check_len("acceleration", n_cells, acceleration.len())?;
        check_finite("phi", phi.cells)?;
        check_finite("phi boundary", phi.boundary)?;
        check_positive("alpha", alpha.cells)?;
        check_positive("alpha boundary", alpha.boundary)?;
        check_finite3("u", u.cells)?;
        check_finite3("u boundary", u.boundary)?;
        match time_derivative {
            TimeDerivative::Given => check_finite3("acceleration", acceleration)?,
            TimeDerivative::Euler {
                old_velocity,
                inverse_time_step,
            } => {
                check_len("old velocity", n_cells, old_velocity.len())?;
                check_finite3("old velocity", old_velocity)?;
                if !(inverse_time_step.is_finite() && inverse_time_step >= 0.0) {
                    return Err(CouplingError::OutOfRange {
                        key: "1/deltaT",
                        value: inverse_time_step,
                        valid: "[0, inf) 1/s",
                    });
                }
                for ((a, now), old) in acceleration.iter_mut().zip(u.cells).zip(old_velocity) {
                    *a = [
                        (now[0] - old[0]) * inverse_time_step,
                        (now[1] - old[1]) * inverse_time_step,
                        (now[2] - old[2]) * inverse_time_step,
                    ];
                }
            }
        }

        let inverse_volumes = &self.inverse_volumes;
        for ((&[p, n], &w), &flux_f) in self.faces.iter().zip(&self.weights).zip(phi.cells) {
            let (p, n) = (p as usize, n as usize);
            let alpha_f = w * alpha.cells[p] + (1.0 - w) * alpha.cells[n];
            let flux = flux_f / alpha_f;
            let (to_p, to_n) = (flux * inverse_volumes[p], flux * inverse_volumes[n]);
            let (up, un) = (u.cells[p], u.cells[n]);
            for d in 0..3 {
                let uf = w * up[d] + (1.0 - w) * un[d];
                acceleration[p][d] += to_p * (uf - up[d]);
                acceleration[n][d] -= to_n * (uf - un[d]);
            }
        }
        for (b, (&p, &w)) in self
            .boundary_cells
            .iter()
            .zip(&self.boundary_weights)
            .enumerate()
        {
            let p = p as usize;
            let alpha_f = w * alpha.cells[p] + (1.0 - w) * alpha.boundary[b];
            let to_p = phi.boundary[b] / alpha_f * inverse_volumes[p];
            let (up, ub) = (u.cells[p], u.boundary[b]);
            for d in 0..3 {
                let uf = w * up[d] + (1.0 - w) * ub[d];
                acceleration[p][d] += to_p * (uf - up[d]);
            }
        }
        // Finite inputs near the top of the f64 range can still overflow.
        check_finite3("Du/Dt", acceleration)
    }
}

fn check_unit_interval(what: &'static str, values: &[f64]) -> Result<()> {
    check_finite(what, values)?;
    match values.iter().position(|w| !(0.0..=1.0).contains(w)) {
        None => Ok(()),
        Some(index) => Err(CouplingError::InvalidValue {
            what,
            index,
            value: values[index],
            valid: "[0, 1]",
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn add_convective_acceleration(
        faces: &FaceInterpolation,
        phi: CellAndBoundary<f64>,
        alpha: CellAndBoundary<f64>,
        u: CellAndBoundary<[f64; 3]>,
        acceleration: &mut [[f64; 3]],
    ) -> Result<()> {
        ConvectiveAcceleration::new(faces)?.compute(
            phi,
            alpha,
            u,
            TimeDerivative::Given,
            acceleration,
        )
    }

    /// A uniform box of nx x ny x nz cubic cells of edge h, internal faces only (the boundary
    /// faces are added by the tests that need them). Cell (i, j, k) has index i + nx (j + ny k).
    struct Box {
        owner: Vec<i32>,
        neighbour: Vec<i32>,
        /// Unit normal axis of each internal face.
        axis: Vec<usize>,
        centres: Vec<[f64; 3]>,
        volumes: Vec<f64>,
        h: f64,
        n: [usize; 3],
    }

    impl Box {
        fn new(n: [usize; 3], h: f64) -> Self {
            let index = |i: usize, j: usize, k: usize| (i + n[0] * (j + n[1] * k)) as i32;
            let (mut owner, mut neighbour, mut axis) = (vec![], vec![], vec![]);
            let mut centres = vec![];
            for k in 0..n[2] {
                for j in 0..n[1] {
                    for i in 0..n[0] {
                        centres.push([
                            (i as f64 + 0.5) * h,
                            (j as f64 + 0.5) * h,
                            (k as f64 + 0.5) * h,
                        ]);
                        let c = [i, j, k];
                        for d in 0..3 {
                            if c[d] + 1 < n[d] {
                                let mut m = c;
                                m[d] += 1;
                                owner.push(index(i, j, k));
                                neighbour.push(index(m[0], m[1], m[2]));
                                axis.push(d);
                            }
                        }
                    }
                }
            }
            let volumes = vec![h * h * h; centres.len()];
            Self {
                owner,
                neighbour,
                axis,
                centres,
                volumes,
                h,
                n,
            }
        }

        fn interior(&self, c: usize) -> bool {
            let (i, j, k) = (
                c % self.n[0],
                (c / self.n[0]) % self.n[1],
                c / (self.n[0] * self.n[1]),
            );
            [i, j, k]
                .iter()
                .zip(self.n)
                .all(|(&x, n)| x > 0 && x + 1 < n)
        }
    }

    #[test]
    fn linear_field_in_uniform_flow_gives_the_analytic_gradient_term() {
        // u = (a x + b y, c z, 0) advected by a uniform interstitial velocity v; with
        // alpha_f = 0.5 the superficial flux is 0.5 v . S_f. In interior cells the linear face
        // interpolation is exact: (v . grad) u = (a v_x + b v_y, c v_z, 0).
        let mesh = Box::new([5, 4, 6], 0.1);
        let (a, b, c) = (2.0, -3.0, 0.5);
        let v = [0.3, -0.2, 0.7];
        let alpha_value = 0.5;
        let area = mesh.h * mesh.h;
        let phi: Vec<f64> = mesh
            .axis
            .iter()
            .map(|&d| alpha_value * v[d] * area)
            .collect();
        let u: Vec<[f64; 3]> = mesh
            .centres
            .iter()
            .map(|x| [a * x[0] + b * x[1], c * x[2], 0.0])
            .collect();
        let alpha = vec![alpha_value; mesh.volumes.len()];
        let weights = vec![0.5; mesh.owner.len()];
        let faces = FaceInterpolation {
            owner: &mesh.owner,
            neighbour: &mesh.neighbour,
            weights: &weights,
            boundary_cells: &[],
            boundary_weights: &[],
            cell_volumes: &mesh.volumes,
        };
        let mut acceleration = vec![[1.0, 2.0, 3.0]; mesh.volumes.len()];
        add_convective_acceleration(
            &faces,
            CellAndBoundary {
                cells: &phi,
                boundary: &[],
            },
            CellAndBoundary {
                cells: &alpha,
                boundary: &[],
            },
            CellAndBoundary {
                cells: &u,
                boundary: &[],
            },
            &mut acceleration,
        )
        .unwrap();
        let expected = [1.0 + a * v[0] + b * v[1], 2.0 + c * v[2], 3.0];
        let mut checked = 0;
        for (cell, got) in acceleration.iter().enumerate() {
            if mesh.interior(cell) {
                for d in 0..3 {
                    assert!(
                        (got[d] - expected[d]).abs() < 1e-12,
                        "cell {cell} component {d}: {} vs {}",
                        got[d],
                        expected[d]
                    );
                }
                checked += 1;
            }
        }
        assert_eq!(checked, 3 * 2 * 4);
    }

    #[test]
    fn uniform_velocity_has_no_convective_acceleration_even_with_a_divergent_flux() {
        // Random fluxes (not divergence-free) and fluid fractions: u_f - u_P = 0 on every face.
        let mesh = Box::new([3, 3, 3], 0.2);
        let phi: Vec<f64> = (0..mesh.owner.len())
            .map(|f| ((f * 7919) % 13) as f64 - 6.0)
            .collect();
        let alpha: Vec<f64> = (0..mesh.volumes.len())
            .map(|c| 0.4 + 0.02 * (c % 11) as f64)
            .collect();
        let u = vec![[1.5, -2.0, 0.25]; mesh.volumes.len()];
        // One boundary face per cell with an outflow, as a coupled patch (weight 0.3).
        let boundary_cells: Vec<i32> = (0..mesh.volumes.len() as i32).collect();
        let boundary_weights = vec![0.3; boundary_cells.len()];
        let boundary_phi = vec![0.01; boundary_cells.len()];
        let boundary_alpha = vec![0.6; boundary_cells.len()];
        let weights = vec![0.5; mesh.owner.len()];
        let faces = FaceInterpolation {
            owner: &mesh.owner,
            neighbour: &mesh.neighbour,
            weights: &weights,
            boundary_cells: &boundary_cells,
            boundary_weights: &boundary_weights,
            cell_volumes: &mesh.volumes,
        };
        let mut acceleration = vec![[0.0; 3]; mesh.volumes.len()];
        add_convective_acceleration(
            &faces,
            CellAndBoundary {
                cells: &phi,
                boundary: &boundary_phi,
            },
            CellAndBoundary {
                cells: &alpha,
                boundary: &boundary_alpha,
            },
            CellAndBoundary {
                cells: &u,
                boundary: &u[..boundary_cells.len()],
            },
            &mut acceleration,
        )
        .unwrap();
        for a in &acceleration {
            assert!(a.iter().all(|x| x.abs() < 1e-12), "{a:?}");
        }
    }

    #[test]
    fn boundary_face_uses_the_patch_value_or_the_coupled_interpolate() {
        // Two cells in a row, x = 0.05 and 0.15 (h = 0.1), one internal face at x = 0.1 and an
        // inflow face at x = 0 on cell 0 with u_B = 0 (plain patch, w = 0). Alpha = 1.
        let volumes = [1e-3, 1e-3];
        let u_cells = [[1.0, 0.0, 0.0], [3.0, 0.0, 0.0]];
        let area = 0.01;
        let run = |w_b: f64| {
            let faces = FaceInterpolation {
                owner: &[0],
                neighbour: &[1],
                weights: &[0.5],
                boundary_cells: &[0],
                boundary_weights: &[w_b],
                cell_volumes: &volumes,
            };
            let mut acceleration = [[0.0; 3]; 2];
            add_convective_acceleration(
                &faces,
                CellAndBoundary {
                    cells: &[area],
                    boundary: &[-area],
                },
                CellAndBoundary {
                    cells: &[1.0, 1.0],
                    boundary: &[1.0],
                },
                CellAndBoundary {
                    cells: &u_cells,
                    boundary: &[[0.0; 3]],
                },
                &mut acceleration,
            )
            .unwrap();
            acceleration
        };
        // Cell 0: internal face F = +0.01, u_f = 2: 0.01 (2 - 1); inflow F = -0.01, u_b = 0:
        // -0.01 (0 - 1) = +0.01; sum 0.02 / 1e-3 = 20. Cell 1: outward F = -0.01, u_f = 2:
        // -0.01 (2 - 3) = 0.01 -> 10.
        let plain = run(0.0);
        assert!((plain[0][0] - 20.0).abs() < 1e-12, "{plain:?}");
        assert!((plain[1][0] - 10.0).abs() < 1e-12, "{plain:?}");
        // Coupled, w = 0.5: u_b = 0.5 (1 + 0) = 0.5, inflow term -0.01 (0.5 - 1) = 0.005.
        let coupled = run(0.5);
        assert!((coupled[0][0] - 15.0).abs() < 1e-12, "{coupled:?}");
    }

    #[test]
    fn bad_input_is_an_error_and_leaves_the_output_alone() {
        let volumes = [1.0, 1.0];
        let u = [[0.0; 3]; 2];
        let mut acceleration = [[7.0; 3]; 2];
        // Face 0 joins cell 0 to `neighbour`; phi and alpha as given, no boundary faces.
        let mut attempt = |neighbour: i32, phi: f64, alpha: [f64; 2]| {
            let faces = FaceInterpolation {
                owner: &[0],
                neighbour: &[neighbour],
                weights: &[0.5],
                boundary_cells: &[],
                boundary_weights: &[],
                cell_volumes: &volumes,
            };
            let field = |cells| CellAndBoundary {
                cells,
                boundary: &[],
            };
            add_convective_acceleration(
                &faces,
                field(&[phi]),
                field(&alpha),
                CellAndBoundary {
                    cells: &u,
                    boundary: &[],
                },
                &mut acceleration,
            )
            .unwrap_err()
        };
        assert!(matches!(
            attempt(2, 1.0, [1.0, 1.0]),
            CouplingError::InvalidFace { face: 0, .. }
        ));
        assert!(matches!(
            attempt(1, 1.0, [1.0, 0.0]),
            CouplingError::InvalidValue {
                what: "alpha",
                index: 1,
                ..
            }
        ));
        assert!(matches!(
            attempt(1, f64::NAN, [1.0, 1.0]),
            CouplingError::NonFinite { what: "phi", .. }
        ));
        assert_eq!(acceleration, [[7.0; 3]; 2]);
    }

    #[test]
    fn euler_time_derivative_plus_convection() {
        // The two-cell row of the boundary test, u_old = u - (0.2, 0.4, -0.6) and dt = 0.1 s:
        // du/dt = (2, 4, -6) m/s^2 on top of the convective 20 and 10 m/s^2 in x.
        let volumes = [1e-3, 1e-3];
        let u_cells = [[1.0, 0.0, 0.0], [3.0, 0.0, 0.0]];
        let old: Vec<[f64; 3]> = u_cells
            .iter()
            .map(|u| [u[0] - 0.2, u[1] - 0.4, u[2] + 0.6])
            .collect();
        let model = ConvectiveAcceleration::new(&FaceInterpolation {
            owner: &[0],
            neighbour: &[1],
            weights: &[0.5],
            boundary_cells: &[0],
            boundary_weights: &[0.0],
            cell_volumes: &volumes,
        })
        .unwrap();
        let mut acceleration = [[f64::NAN; 3]; 2];
        model
            .compute(
                CellAndBoundary {
                    cells: &[0.01],
                    boundary: &[-0.01],
                },
                CellAndBoundary {
                    cells: &[1.0, 1.0],
                    boundary: &[1.0],
                },
                CellAndBoundary {
                    cells: &u_cells,
                    boundary: &[[0.0; 3]],
                },
                TimeDerivative::Euler {
                    old_velocity: &old,
                    inverse_time_step: 10.0,
                },
                &mut acceleration,
            )
            .unwrap();
        let expected = [[22.0, 4.0, -6.0], [12.0, 4.0, -6.0]];
        for (got, want) in acceleration.iter().zip(expected) {
            for d in 0..3 {
                assert!((got[d] - want[d]).abs() < 1e-9, "{acceleration:?}");
            }
        }
    }
}

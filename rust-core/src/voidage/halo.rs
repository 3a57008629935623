//! Parallel (domain-decomposed) support for the diffusion models: the faces this rank shares with
//! other ranks, and the communication the diffusion needs across them.
//!
//! A mesh decomposed for MPI has *processor faces*: boundary faces of this rank whose other side
//! is a cell of another rank. The diffusion treats them like internal faces whose neighbour value
//! comes from a [`Halo`] exchange, so a decomposed run gives the serial field to round-off.
//! The crate stays free of MPI: the caller (the OpenFOAM side) implements [`Halo`] with its own
//! communication (`processorFvPatchField`s and `reduce`).

use std::sync::atomic::{AtomicU64, Ordering};

use super::tensor_grid::TensorGrid;
use crate::error::{check_finite, check_len, CouplingError, Result};
use crate::mesh::check_positive;
use crate::voidage::MeshTopology;

/// Communication between the ranks of a decomposed mesh, as the diffusion needs it.
///
/// Every rank must make the same sequence of calls (they are collective). The serial
/// implementation is [`SerialHalo`].
pub trait Halo {
    /// `local[i]` is this rank's value in the cell next to processor face `i` (the order of
    /// [`ProcessorFaces`]); writes into `remote[i]` the value of the cell on the other side.
    /// Several fields go in one call as consecutive blocks of [`ProcessorFaces::len`] values
    /// (`local[j n + i]`: field `j`, face `i`), so that each neighbour rank gets one message,
    /// not one per field; `remote` has the same layout.
    fn exchange(&mut self, local: &[f64], remote: &mut [f64]);
    /// Largest `x` over all ranks.
    fn reduce_max(&mut self, x: f64) -> f64;
    /// Smallest `x` over all ranks.
    fn reduce_min(&mut self, x: f64) -> f64;
    /// Entry-wise largest value over all ranks, in place (all ranks pass the same length).
    fn reduce_max_in_place(&mut self, values: &mut [f64]);
}

/// The one-rank [`Halo`]: no processor faces, reductions are the identity.
#[derive(Debug, Clone, Copy, Default)]
pub struct SerialHalo;

impl Halo for SerialHalo {
    fn exchange(&mut self, _local: &[f64], remote: &mut [f64]) {
        // No processor faces in a serial run; a caller passing some gets zero neighbours.
        remote.fill(0.0);
    }
    fn reduce_max(&mut self, x: f64) -> f64 {
        x
    }
    fn reduce_min(&mut self, x: f64) -> f64 {
        x
    }
    fn reduce_max_in_place(&mut self, _values: &mut [f64]) {}
}

/// The processor faces of this rank: for each, the cell on this side and |S_f| / |d_PN| with
/// d_PN from this cell's centre to the neighbour-rank cell's centre (as for an internal face).
#[derive(Debug, Clone, Copy, Default)]
pub struct ProcessorFaces<'a> {
    /// Cell of this rank next to each processor face.
    pub cells: &'a [i32],
    /// |S_f| / |d_PN| of each processor face, m.
    pub coefficient: &'a [f64],
}

impl ProcessorFaces<'_> {
    /// Number of processor faces.
    #[must_use]
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    /// `true` if this rank has no processor faces (a serial run).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    pub(crate) fn validate(&self, n_cells: usize) -> Result<()> {
        check_len(
            "processor_coefficient",
            self.cells.len(),
            self.coefficient.len(),
        )?;
        check_finite("processor_coefficient", self.coefficient)?;
        if let Some(index) = self.coefficient.iter().position(|&c| c < 0.0) {
            return Err(CouplingError::InvalidValue {
                what: "processor_coefficient",
                index,
                value: self.coefficient[index],
                valid: "[0, inf) m",
            });
        }
        if let Some(index) = self
            .cells
            .iter()
            .position(|&c| usize::try_from(c).map_or(true, |c| c >= n_cells))
        {
            return Err(CouplingError::InvalidCell {
                index,
                cell: i64::from(self.cells[index]),
            });
        }
        Ok(())
    }
}

/// The internal faces of each cell (compressed rows), with the cell on the other side per entry,
/// so that the searches that stay near the particles step from cell to cell without a second
/// lookup through the face's owner and neighbour.
#[derive(Debug, Clone, Default)]
pub(crate) struct CellFaces {
    /// Unique per construction (clones share it: their data is the same), so that results
    /// derived from a mesh can be recognised as being of that mesh.
    id: u64,
    start: Vec<u32>,
    faces: Vec<u32>,
    /// The cell across each entry's face.
    other: Vec<u32>,
    /// The (i, j, k) grid the faces form, if they do (a blockMesh box).
    grid: Option<TensorGrid>,
}

impl CellFaces {
    /// Builds the rows of a validated topology.
    pub(crate) fn new(topology: &MeshTopology) -> Self {
        static NEXT_ID: AtomicU64 = AtomicU64::new(1);
        let n = topology.n_cells();
        let mut start = vec![0u32; n + 1];
        for f in 0..topology.n_faces() {
            start[topology.owner[f] as usize + 1] += 1;
            start[topology.neighbour[f] as usize + 1] += 1;
        }
        for c in 0..n {
            start[c + 1] += start[c];
        }
        let mut fill: Vec<u32> = start[..n].to_vec();
        let mut faces = vec![0u32; start[n] as usize];
        let mut other = vec![0u32; start[n] as usize];
        for f in 0..topology.n_faces() {
            let (o, nb) = (topology.owner[f] as usize, topology.neighbour[f] as usize);
            for (c, across) in [(o, nb), (nb, o)] {
                faces[fill[c] as usize] = f as u32;
                other[fill[c] as usize] = across as u32;
                fill[c] += 1;
            }
        }
        Self {
            id: NEXT_ID.fetch_add(1, Ordering::Relaxed),
            start,
            faces,
            other,
            grid: TensorGrid::detect(topology),
        }
    }

    /// Identity of the mesh these rows were built from.
    pub(crate) fn id(&self) -> u64 {
        self.id
    }

    /// The (i, j, k) grid of the mesh, if its faces form one.
    pub(crate) fn grid(&self) -> Option<&TensorGrid> {
        self.grid.as_ref()
    }

    /// Entries of cell `c`.
    #[inline]
    fn range(&self, c: usize) -> std::ops::Range<usize> {
        self.start[c] as usize..self.start[c + 1] as usize
    }

    /// Internal faces of cell `c`.
    #[inline]
    pub(crate) fn of(&self, c: usize) -> &[u32] {
        &self.faces[self.range(c)]
    }

    /// Cells across the faces of cell `c`.
    #[inline]
    pub(crate) fn neighbours_of(&self, c: usize) -> &[u32] {
        &self.other[self.range(c)]
    }
}

/// Owned, validated mesh description for the diffusion models: the internal faces of
/// [`MeshTopology`] plus the [`ProcessorFaces`]. Build it once per mesh; per-step calls then skip
/// the O(faces) validation.
#[derive(Debug, Clone, Default)]
pub struct DiffusionMesh {
    owner: Vec<i32>,
    neighbour: Vec<i32>,
    face_coefficient: Vec<f64>,
    cell_volumes: Vec<f64>,
    cell_size: Vec<f64>,
    processor_cells: Vec<i32>,
    processor_coefficient: Vec<f64>,
    adjacency: CellFaces,
}

impl DiffusionMesh {
    /// Copies and validates the mesh (see [`MeshTopology::new`] and [`ProcessorFaces`]).
    ///
    /// # Errors
    /// As [`MeshTopology::new`]; [`CouplingError::InvalidCell`] / [`CouplingError::InvalidValue`]
    /// for a processor face outside the mesh or with a negative coefficient.
    pub fn new(topology: &MeshTopology, processor: &ProcessorFaces) -> Result<Self> {
        topology.validate()?;
        processor.validate(topology.n_cells())?;
        check_positive("cell_size", topology.cell_size)?;
        if topology.n_faces() >= u32::MAX as usize || topology.n_cells() >= u32::MAX as usize {
            return Err(CouplingError::InvalidValue {
                what: "mesh size",
                index: 0,
                value: topology.n_faces() as f64,
                valid: "fewer than 2^32 cells and faces",
            });
        }
        Ok(Self {
            adjacency: CellFaces::new(topology),
            owner: topology.owner.to_vec(),
            neighbour: topology.neighbour.to_vec(),
            face_coefficient: topology.face_coefficient.to_vec(),
            cell_volumes: topology.cell_volumes.to_vec(),
            cell_size: topology.cell_size.to_vec(),
            processor_cells: processor.cells.to_vec(),
            processor_coefficient: processor.coefficient.to_vec(),
        })
    }

    /// The internal-face view (validated at construction).
    #[must_use]
    pub fn topology(&self) -> MeshTopology<'_> {
        MeshTopology {
            owner: &self.owner,
            neighbour: &self.neighbour,
            face_coefficient: &self.face_coefficient,
            cell_volumes: &self.cell_volumes,
            cell_size: &self.cell_size,
        }
    }

    /// The processor faces (empty in a serial run).
    #[must_use]
    pub fn processor(&self) -> ProcessorFaces<'_> {
        ProcessorFaces {
            cells: &self.processor_cells,
            coefficient: &self.processor_coefficient,
        }
    }

    /// Number of cells.
    #[must_use]
    pub fn n_cells(&self) -> usize {
        self.cell_volumes.len()
    }

    /// Internal faces of each cell.
    pub(crate) fn adjacency(&self) -> &CellFaces {
        &self.adjacency
    }

    /// Cells along each axis when the internal faces form an (i, j, k) grid (a single-block
    /// blockMesh box, in OpenFOAM's face order): the serial whole-mesh sweeps then gather each
    /// cell's rate by axis (`tensor_grid.rs`) instead of going face by face. `None` otherwise.
    #[must_use]
    pub fn grid_extents(&self) -> Option<[usize; 3]> {
        self.adjacency.grid().map(TensorGrid::extents)
    }

    /// Cell volumes, m^3.
    #[must_use]
    pub fn cell_volumes(&self) -> &[f64] {
        &self.cell_volumes
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validates_processor_faces() {
        let v = [1.0; 2];
        let topo = MeshTopology::new(&[0], &[1], &[1.0], &v, &v).unwrap();
        let ok = ProcessorFaces {
            cells: &[1],
            coefficient: &[2.0],
        };
        let mesh = DiffusionMesh::new(&topo, &ok).unwrap();
        assert_eq!(mesh.processor().len(), 1);
        assert_eq!(mesh.topology().n_faces(), 1);
        for (cells, coefficient) in [(&[2][..], &[1.0][..]), (&[0], &[-1.0]), (&[0], &[])] {
            let bad = ProcessorFaces { cells, coefficient };
            assert!(DiffusionMesh::new(&topo, &bad).is_err());
        }
    }
}

//! The implicit surface's zero level set as a triangle mesh (annex D §III-B: "find the
//! isosurface of value 0"), and its PLY export.
//!
//! Ψ's mean is sampled on a regular grid over a box (one random-field query per vertical
//! column, [`Gpis::column`]) and meshed by naive surface nets (fast-surface-nets). Its sign
//! convention, negative inside, is ours: Ψ = −1 below the surface, +1 above, so the ground and
//! objects are the inside. Far from all training points Ψ is the random field's signed height
//! ([`crate::gpis`]), so the grid may cover the whole VRS box at little cost.

use std::io::Write;
use std::path::Path;

use fast_surface_nets::ndshape::{RuntimeShape, Shape};
use fast_surface_nets::{SurfaceNetsBuffer, surface_nets};
use ply_rs_bw::ply::{
    Addable, DefaultElement, ElementDef, Encoding, Ply, Property, PropertyDef, PropertyType,
    ScalarType,
};
use ply_rs_bw::writer::Writer;
use rayon::prelude::*;

use crate::gpis::Gpis;
use crate::{Error, check_positive};

/// Most grid nodes an extraction samples.
pub const MAX_NODES: usize = 50_000_000;

/// An axis-aligned box sampled every `cell_m`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Volume {
    /// Lowest corner, m.
    pub min: [f64; 3],
    /// Highest corner, m (rounded up to a whole cell).
    pub max: [f64; 3],
    /// Grid spacing, m.
    pub cell_m: f64,
}

/// A triangle mesh, m.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions, m.
    pub positions: Vec<[f64; 3]>,
    /// Triangles as indices into `positions`.
    pub triangles: Vec<[u32; 3]>,
}

impl Volume {
    /// Nodes per axis.
    fn nodes(&self) -> Result<[usize; 3], Error> {
        check_positive("cell_m", self.cell_m)?;
        let mut n = [0; 3];
        for (d, nodes) in n.iter_mut().enumerate() {
            let span = self.max[d] - self.min[d];
            if !(span > 0.0 && span.is_finite() && self.min[d].is_finite()) {
                return Err(Error::BadParameter {
                    name: "volume extent",
                    value: span,
                });
            }
            // At least 2 nodes per axis: one cell.
            *nodes = ((span / self.cell_m).ceil() as usize + 1).max(2);
        }
        let total = n[0].saturating_mul(n[1]).saturating_mul(n[2]);
        if total > MAX_NODES {
            return Err(Error::GridTooLarge {
                cells: total,
                limit: MAX_NODES,
            });
        }
        Ok(n)
    }
}

/// Samples Ψ's mean on `volume`'s grid and extracts its zero level set.
pub fn extract(gpis: &Gpis, volume: &Volume) -> Result<Mesh, Error> {
    let [nx, ny, nz] = volume.nodes()?;
    let c = volume.cell_m;
    let zs: Vec<f64> = (0..nz).map(|k| volume.min[2] + k as f64 * c).collect();
    // One column per (i, j), j-major like the grid below.
    let columns: Vec<Vec<f64>> = (0..nx * ny)
        .into_par_iter()
        .map(|ij| {
            let (i, j) = (ij % nx, ij / nx);
            gpis.column(
                volume.min[0] + i as f64 * c,
                volume.min[1] + j as f64 * c,
                &zs,
            )
        })
        .collect();
    let shape = RuntimeShape::<u32, 3>::new([nx as u32, ny as u32, nz as u32]);
    let mut sdf = vec![0f32; nx * ny * nz];
    for (ij, column) in columns.iter().enumerate() {
        let (i, j) = (ij % nx, ij / nx);
        for (k, v) in column.iter().enumerate() {
            sdf[shape.linearize([i as u32, j as u32, k as u32]) as usize] = *v as f32;
        }
    }
    let mut buffer = SurfaceNetsBuffer::default();
    surface_nets(
        &sdf,
        &shape,
        [0; 3],
        [nx as u32 - 1, ny as u32 - 1, nz as u32 - 1],
        &mut buffer,
    );
    let positions = buffer
        .positions
        .iter()
        .map(|p| std::array::from_fn(|d| volume.min[d] + f64::from(p[d]) * c))
        .collect();
    let triangles = buffer
        .indices
        .chunks_exact(3)
        .map(|t| [t[0], t[1], t[2]])
        .collect();
    Ok(Mesh {
        positions,
        triangles,
    })
}

/// Writes `mesh` as binary little-endian PLY: vertex (float x, y, z) and face
/// (list uchar int vertex_indices), as Open3D and CloudCompare read.
pub fn write_mesh_ply(path: &Path, mesh: &Mesh) -> Result<(), Error> {
    let io = |source| Error::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut out = std::io::BufWriter::new(std::fs::File::create(path).map_err(io)?);
    write_mesh_to(&mut out, mesh).map_err(io)?;
    out.flush().map_err(io)
}

/// [`write_mesh_ply`] into any writer.
pub fn write_mesh_to(out: &mut impl Write, mesh: &Mesh) -> std::io::Result<()> {
    let mut ply = Ply::<DefaultElement>::new();
    ply.header.encoding = Encoding::BinaryLittleEndian;
    let mut vertex = ElementDef::new("vertex".to_string());
    for name in ["x", "y", "z"] {
        vertex.properties.add(PropertyDef::new(
            name.to_string(),
            PropertyType::Scalar(ScalarType::Float),
        ));
    }
    ply.header.elements.add(vertex);
    let mut face = ElementDef::new("face".to_string());
    face.properties.add(PropertyDef::new(
        "vertex_indices".to_string(),
        PropertyType::List(ScalarType::UChar, ScalarType::Int),
    ));
    ply.header.elements.add(face);
    let vertices = mesh
        .positions
        .iter()
        .map(|p| {
            let mut e = DefaultElement::new();
            for (name, v) in ["x", "y", "z"].iter().zip(p) {
                e.insert((*name).to_string(), Property::Float(*v as f32));
            }
            e
        })
        .collect();
    let faces = mesh
        .triangles
        .iter()
        .map(|t| {
            let mut e = DefaultElement::new();
            e.insert(
                "vertex_indices".to_string(),
                Property::ListInt(t.iter().map(|&i| i as i32).collect()),
            );
            e
        })
        .collect();
    ply.payload.insert("vertex".to_string(), vertices);
    ply.payload.insert("face".to_string(), faces);
    Writer::new().write_ply(out, &mut ply).map(|_| ())
}

//! PLY files in and out: reads the `vertex` element's x, y, z (float or double; nx, ny, nz too
//! when all three are there) from ascii or binary files, writes binary little-endian float.
//!
//! ply-rs-bw (the maintained fork of ply-rs) parses; a file that it cannot parse, or that has no
//! usable vertex element, is an [`Error`] naming the file, never a panic (`fuzz/fuzz_targets/
//! ply_cloud.rs`).

use std::io::{BufRead, BufReader, Write};
use std::path::Path;

use ply_rs_bw::parser::Parser;
use ply_rs_bw::ply::{
    Addable, ElementDef, Encoding, Ply, Property, PropertyAccess, PropertyDef, PropertyType,
    ScalarType,
};
use ply_rs_bw::writer::Writer;

use crate::cloud::PointCloud;
use crate::error::Error;

/// One element as read: only the six properties we use, as f64 (NaN when absent).
#[derive(Debug, Clone, Copy)]
struct Vertex([f64; 6]);

const NAMES: [&str; 6] = ["x", "y", "z", "nx", "ny", "nz"];

impl PropertyAccess for Vertex {
    fn new() -> Self {
        Vertex([f64::NAN; 6])
    }

    fn set_property(&mut self, name: &str, property: Property) {
        if let Some(k) = NAMES.iter().position(|n| *n == name) {
            self.0[k] = match property {
                Property::Float(v) => f64::from(v),
                Property::Double(v) => v,
                _ => f64::NAN,
            };
        }
    }

    fn get_float(&self, name: &str) -> Option<f32> {
        NAMES
            .iter()
            .position(|n| *n == name)
            .map(|k| self.0[k] as f32)
    }
}

/// The error for a file that reads but is wrong; the codec's multi-line messages on one line.
fn bad(path: &Path, reason: impl Into<String>) -> Error {
    let reason: String = reason.into();
    let lines: Vec<&str> = reason
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect();
    Error::BadPly {
        path: path.to_path_buf(),
        reason: lines.join("; "),
    }
}

/// Reads a cloud from a PLY file.
pub fn read(path: &Path) -> Result<PointCloud, Error> {
    let file = std::fs::File::open(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    read_from(&mut BufReader::new(file), path)
}

/// Reads a cloud from PLY bytes; `path` names them in errors.
pub fn read_from(reader: &mut impl BufRead, path: &Path) -> Result<PointCloud, Error> {
    let parser = Parser::<Vertex>::new();
    let header = parser
        .read_header(reader)
        .map_err(|e| bad(path, format!("header: {e}")))?;
    let Some(vertex) = header.elements.get("vertex") else {
        return Err(bad(path, "no `vertex` element"));
    };
    let is_float = |name: &str| {
        vertex.properties.get(name).is_some_and(|p| {
            matches!(
                p.data_type,
                PropertyType::Scalar(ScalarType::Float) | PropertyType::Scalar(ScalarType::Double)
            )
        })
    };
    for name in ["x", "y", "z"] {
        if !is_float(name) {
            return Err(bad(
                path,
                format!("the vertex element has no float or double property `{name}`"),
            ));
        }
    }
    let with_normals = ["nx", "ny", "nz"].iter().all(|n| is_float(n));
    let payload = parser
        .read_payload(reader, &header)
        .map_err(|e| bad(path, format!("data: {e}")))?;
    let rows = payload.get("vertex").map(Vec::as_slice).unwrap_or(&[]);
    let mut points = Vec::with_capacity(rows.len());
    let mut normals = Vec::with_capacity(if with_normals { rows.len() } else { 0 });
    for (i, v) in rows.iter().enumerate() {
        let p = [v.0[0] as f32, v.0[1] as f32, v.0[2] as f32];
        if !p.iter().all(|c| c.is_finite()) {
            return Err(bad(
                path,
                format!("vertex {i} is not finite (or out of f32 range)"),
            ));
        }
        points.push(p);
        if with_normals {
            normals.push([v.0[3] as f32, v.0[4] as f32, v.0[5] as f32]);
        }
    }
    let cloud = if with_normals && normals.iter().flatten().all(|c| c.is_finite()) {
        PointCloud::with_normals(&points, &normals)
    } else {
        None
    };
    Ok(cloud.unwrap_or_else(|| PointCloud::from_points(&points)))
}

/// Writes a cloud as binary little-endian PLY (float x, y, z, and nx, ny, nz with normals).
pub fn write(path: &Path, cloud: &PointCloud) -> Result<(), Error> {
    let io = |source| Error::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut out = std::io::BufWriter::new(std::fs::File::create(path).map_err(io)?);
    write_to(&mut out, cloud).map_err(io)?;
    out.flush().map_err(io)
}

/// Writes a cloud as binary little-endian PLY into `out`.
pub fn write_to(out: &mut impl Write, cloud: &PointCloud) -> std::io::Result<()> {
    let mut ply = Ply::<Vertex>::new();
    ply.header.encoding = Encoding::BinaryLittleEndian;
    let mut element = ElementDef::new("vertex".to_string());
    let names: &[&str] = if cloud.normals().is_some() {
        &NAMES
    } else {
        &NAMES[..3]
    };
    for name in names {
        element.properties.add(PropertyDef::new(
            (*name).to_string(),
            PropertyType::Scalar(ScalarType::Float),
        ));
    }
    ply.header.elements.add(element);
    let rows: Vec<Vertex> = (0..cloud.len())
        .map(|i| {
            let p = cloud.point(i);
            let n = cloud.normals().map_or([f32::NAN; 3], |n| n.get(i));
            Vertex([p[0], p[1], p[2], n[0], n[1], n[2]].map(f64::from))
        })
        .collect();
    ply.payload.insert("vertex".to_string(), rows);
    Writer::new().write_ply(out, &mut ply).map(|_| ())
}

//! VTK XML unstructured grids of points (one vertex cell per particle), through vtkio.

use super::{write_atomic, OutputError};
use crate::math::{Real, Vec3};
use std::path::Path;
use vtkio::model::{
    Attribute, Attributes, ByteOrder, CellType, Cells, DataSet, UnstructuredGridPiece, Version,
    VertexNumbers, Vtk,
};

/// A named per-point array.
pub enum PointArray {
    /// One real per point.
    Scalar(&'static str, Vec<Real>),
    /// Three reals per point.
    Vector(&'static str, Vec<Vec3>),
    /// One small integer per point.
    Byte(&'static str, Vec<u8>),
    /// One unsigned integer per point.
    Index(&'static str, Vec<u32>),
}

/// Writes `points` with `arrays` as a `.vtu` file (base64 binary, little endian), atomically.
pub fn write_points(
    path: &Path,
    points: &[Vec3],
    arrays: Vec<PointArray>,
) -> Result<(), OutputError> {
    let n = points.len();
    let flat: Vec<Real> = points.iter().flat_map(|p| [p.x, p.y, p.z]).collect();
    let cells = Cells {
        cell_verts: VertexNumbers::XML {
            connectivity: (0..n as u64).collect(),
            offsets: (1..=n as u64).collect(),
        },
        types: vec![CellType::Vertex; n],
    };
    let point = arrays
        .into_iter()
        .map(|a| match a {
            PointArray::Scalar(name, v) => Attribute::scalars(name, 1).with_data(v),
            PointArray::Vector(name, v) => Attribute::generic(name, 3).with_data(
                v.iter()
                    .flat_map(|p| [p.x, p.y, p.z])
                    .collect::<Vec<Real>>(),
            ),
            PointArray::Byte(name, v) => Attribute::scalars(name, 1).with_data(v),
            PointArray::Index(name, v) => Attribute::scalars(name, 1).with_data(v),
        })
        .collect();
    let vtk = Vtk {
        version: Version::new_xml(1, 0),
        byte_order: ByteOrder::LittleEndian,
        title: String::new(),
        file_path: None,
        data: DataSet::inline(UnstructuredGridPiece {
            points: flat.into(),
            cells,
            data: Attributes {
                point,
                cell: Vec::new(),
            },
        }),
    };
    let mut bytes = Vec::new();
    vtk.write_xml(&mut bytes).map_err(|e| OutputError::Vtk {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    write_atomic(path, &bytes)
}

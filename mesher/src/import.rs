//! Loading STL (ASCII or binary, through stl_io) and OBJ (through tobj) into a checked,
//! welded, outward-oriented triangle soup.
//!
//! CAD exports are messy, so nothing here trusts the file: vertices are welded with a tolerance
//! relative to the mesh size, degenerate triangles are dropped and counted, and the topology is
//! checked (closed, manifold, consistently oriented, outward). A mesh that is inside out is
//! flipped with a warning; any other defect is refused with what, how much and where.

use crate::topology::{check_topology, Topology};
use crate::MeshImportError;
use std::collections::HashMap;
use std::path::Path;

/// A closed, consistently and outward oriented triangle mesh, in metres.
#[derive(Clone, Debug)]
pub struct SurfaceMesh {
    /// Welded vertex positions, m.
    pub vertices: Vec<[f64; 3]>,
    /// Triangles (counter-clockwise seen from outside).
    pub triangles: Vec<[u32; 3]>,
    /// What the import found and did.
    pub report: ImportReport,
}

/// What the import found in the file, and what it changed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ImportReport {
    /// Triangles in the file.
    pub file_triangles: usize,
    /// Vertices in the file (three per triangle for STL).
    pub file_vertices: usize,
    /// Vertices after welding.
    pub vertices: usize,
    /// Degenerate (zero-area or repeated-vertex) triangles dropped.
    pub degenerate_dropped: usize,
    /// Whether the mesh was inside out and was flipped.
    pub flipped: bool,
    /// Connected shells.
    pub shells: usize,
    /// Enclosed volume, m^3.
    pub volume: f64,
    /// Surface area, m^2.
    pub area: f64,
    /// Bounding box, m.
    pub lo: [f64; 3],
    /// Bounding box, m.
    pub hi: [f64; 3],
    /// Warnings worth showing the user.
    pub warnings: Vec<String>,
}

/// Vertex positions and triangles as read from a file.
type Soup = (Vec<[f64; 3]>, Vec<[u32; 3]>);

/// Loads `path` (`.stl` or `.obj`, by extension; case-insensitive), scales it to metres by
/// `scale`, and checks it.
pub fn load_mesh(path: &Path, scale: f64) -> Result<SurfaceMesh, MeshImportError> {
    let file = path.display().to_string();
    if !(scale.is_finite() && scale > 0.0) {
        return Err(MeshImportError::BadScale { file, scale });
    }
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_lowercase())
        .unwrap_or_default();
    let (verts, tris) = match ext.as_str() {
        "stl" => read_stl(path, &file)?,
        "obj" => read_obj(path, &file)?,
        _ => {
            return Err(MeshImportError::UnknownFormat {
                file,
                extension: ext,
            })
        }
    };
    build(&file, verts, tris, scale)
}

/// Checks an in-memory triangle soup (vertex positions in file units, scaled by `scale`).
pub fn build(
    file: &str,
    verts: Vec<[f64; 3]>,
    tris: Vec<[u32; 3]>,
    scale: f64,
) -> Result<SurfaceMesh, MeshImportError> {
    let file = file.to_string();
    if tris.is_empty() {
        return Err(MeshImportError::Empty { file });
    }
    if let Some((i, v)) = verts
        .iter()
        .enumerate()
        .find(|(_, v)| !v.iter().all(|c| c.is_finite()))
    {
        return Err(MeshImportError::NonFinite {
            file,
            vertex: i,
            value: *v,
        });
    }
    if let Some(t) = tris
        .iter()
        .position(|t| t.iter().any(|&i| i as usize >= verts.len()))
    {
        return Err(MeshImportError::BadIndex {
            file,
            triangle: t,
            vertices: verts.len(),
        });
    }
    let verts: Vec<[f64; 3]> = verts.iter().map(|v| v.map(|c| c * scale)).collect();
    let (lo, hi) = bounds(&verts);
    let diag = (0..3).map(|a| (hi[a] - lo[a]).powi(2)).sum::<f64>().sqrt();
    if diag == 0.0 {
        return Err(MeshImportError::Empty { file });
    }
    let mut report = ImportReport {
        file_triangles: tris.len(),
        file_vertices: verts.len(),
        lo,
        hi,
        ..Default::default()
    };
    // Weld: positions within 1e-7 of the diagonal become one vertex.
    let tol = 1e-7 * diag;
    let (welded, remap) = weld(&verts, tol);
    report.vertices = welded.len();
    let mut triangles = Vec::with_capacity(tris.len());
    for t in &tris {
        let t = t.map(|i| remap[i as usize]);
        let area2 = cross_norm(&welded, t);
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] || area2 <= tol * tol {
            report.degenerate_dropped += 1;
        } else {
            triangles.push(t);
        }
    }
    if triangles.is_empty() {
        return Err(MeshImportError::Empty { file });
    }
    let topo: Topology =
        check_topology(&welded, &triangles).map_err(|d| d.into_error(&file, &welded))?;
    report.shells = topo.shells;
    report.area = triangles
        .iter()
        .map(|&t| 0.5 * cross_norm(&welded, t).sqrt())
        .sum();
    let volume = signed_volume(&welded, &triangles);
    if volume < 0.0 {
        for t in &mut triangles {
            t.swap(1, 2);
        }
        report.flipped = true;
        report
            .warnings
            .push("the mesh was inside out (normals pointing in); it has been flipped".into());
    }
    report.volume = volume.abs();
    if topo.inverted_shells > 0 {
        report.warnings.push(format!(
            "{} of {} shells enclose negative volume: they are holes (cores) in the cavity",
            topo.inverted_shells, topo.shells
        ));
    }
    if report.degenerate_dropped > 0 {
        report.warnings.push(format!(
            "{} degenerate triangles dropped",
            report.degenerate_dropped
        ));
    }
    Ok(SurfaceMesh {
        vertices: welded,
        triangles,
        report,
    })
}

fn read_stl(path: &Path, file: &str) -> Result<Soup, MeshImportError> {
    let mut bytes = std::fs::read(path).map_err(|e| MeshImportError::Read {
        file: file.to_string(),
        message: e.to_string(),
    })?;
    // A binary STL whose 80-byte header starts with "solid " would be read as ASCII: decide by
    // size (84 + 50 n bytes for n triangles) first, and blank such a header.
    if bytes.len() >= 84 {
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
        if bytes.len() == 84 + 50 * n && bytes.starts_with(b"solid") {
            bytes[..5].copy_from_slice(b"bin  ");
        } else if !bytes.starts_with(b"solid") && bytes.len() < 84 + 50 * n {
            return Err(MeshImportError::Truncated {
                file: file.to_string(),
                message: format!(
                    "binary STL header promises {n} triangles ({} bytes) but the file has {} bytes",
                    84 + 50 * n,
                    bytes.len()
                ),
            });
        }
    }
    let mesh =
        stl_io::read_stl(&mut std::io::Cursor::new(bytes)).map_err(|e| MeshImportError::Parse {
            file: file.to_string(),
            message: e.to_string(),
        })?;
    let verts = mesh
        .vertices
        .iter()
        .map(|v| v.0.map(|c| c as f64))
        .collect();
    let tris = mesh
        .faces
        .iter()
        .map(|f| f.vertices.map(|i| i as u32))
        .collect();
    Ok((verts, tris))
}

fn read_obj(path: &Path, file: &str) -> Result<Soup, MeshImportError> {
    let opts = tobj::LoadOptions {
        triangulate: true,
        single_index: false,
        ..Default::default()
    };
    let (models, _) = tobj::load_obj(path, &opts).map_err(|e| MeshImportError::Parse {
        file: file.to_string(),
        message: e.to_string(),
    })?;
    // All objects of the file form one surface; their vertices are welded together.
    let (mut verts, mut tris) = (Vec::new(), Vec::new());
    for m in &models {
        let base = verts.len() as u32;
        let p = &m.mesh.positions;
        verts.extend(
            p.chunks_exact(3)
                .map(|c| [c[0] as f64, c[1] as f64, c[2] as f64]),
        );
        tris.extend(
            m.mesh
                .indices
                .chunks_exact(3)
                .map(|c| [c[0] + base, c[1] + base, c[2] + base]),
        );
    }
    Ok((verts, tris))
}

/// Merges positions closer than `tol` (a hash grid of cell `tol`, checking neighbour cells).
fn weld(verts: &[[f64; 3]], tol: f64) -> (Vec<[f64; 3]>, Vec<u32>) {
    let key = |p: &[f64; 3]| p.map(|c| (c / tol).floor() as i64);
    let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
    let mut out: Vec<[f64; 3]> = Vec::new();
    let mut remap = Vec::with_capacity(verts.len());
    for p in verts {
        let k = key(p);
        let mut found = None;
        'search: for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    if let Some(list) = grid.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) {
                        for &i in list {
                            let q = out[i as usize];
                            if (0..3).all(|a| (q[a] - p[a]).abs() <= tol) {
                                found = Some(i);
                                break 'search;
                            }
                        }
                    }
                }
            }
        }
        let idx = found.unwrap_or_else(|| {
            out.push(*p);
            let i = (out.len() - 1) as u32;
            grid.entry(k).or_default().push(i);
            i
        });
        remap.push(idx);
    }
    (out, remap)
}

/// |(b - a) x (c - a)|^2 (four times the squared area).
fn cross_norm(v: &[[f64; 3]], t: [u32; 3]) -> f64 {
    let n = normal(v, t);
    n[0] * n[0] + n[1] * n[1] + n[2] * n[2]
}

/// (b - a) x (c - a): twice the area times the unit normal.
pub(crate) fn normal(v: &[[f64; 3]], t: [u32; 3]) -> [f64; 3] {
    let (a, b, c) = (v[t[0] as usize], v[t[1] as usize], v[t[2] as usize]);
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let w = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    [
        u[1] * w[2] - u[2] * w[1],
        u[2] * w[0] - u[0] * w[2],
        u[0] * w[1] - u[1] * w[0],
    ]
}

/// Enclosed volume by the divergence theorem (positive for outward normals).
pub(crate) fn signed_volume(v: &[[f64; 3]], tris: &[[u32; 3]]) -> f64 {
    // Relative to the first vertex, to keep the sum well conditioned far from the origin.
    let o = v[tris[0][0] as usize];
    tris.iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| {
                let p = v[i as usize];
                [p[0] - o[0], p[1] - o[1], p[2] - o[2]]
            });
            a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                + a[2] * (b[0] * c[1] - b[1] * c[0])
        })
        .sum::<f64>()
        / 6.0
}

fn bounds(v: &[[f64; 3]]) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in v {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    (lo, hi)
}

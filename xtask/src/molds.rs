//! `cargo xtask molds`: writes the benchmark molds of CASES.md (cases 5 and 6) as STL and OBJ.
//!
//! Both cavities are 2D outlines (mm) extruded over z in [0, 2] mm: side walls from the outline's
//! edges, top and bottom by ear clipping on the outline's own vertices, so the surface is
//! watertight with no T-junctions. Deterministic: running it again rewrites the same bytes.

use std::fmt::Write;
use std::path::Path;

/// A mold: name, outline (counter-clockwise seen from +z, mm) and its gate for `sprue mesh`.
struct Mold {
    name: &'static str,
    outline: &'static [[f64; 2]],
    gate: &'static str,
}

const MOLDS: &[Mold] = &[
    // CASES.md case 5: plate 40 x 20 x 2 mm with an edge gate channel x in [-5, 0], y in [-2, 2].
    Mold {
        name: "thin_plate",
        outline: &[
            [-5.0, -2.0],
            [0.0, -2.0],
            [0.0, -10.0],
            [40.0, -10.0],
            [40.0, 10.0],
            [0.0, 10.0],
            [0.0, 2.0],
            [-5.0, 2.0],
        ],
        gate: "rect:-5,-2,0:-5,2,2",
    },
    // CASES.md case 6: top arm x [0, 25] y [30, 40], middle x [15, 25] y [0, 40], bottom x [15, 40]
    // y [0, 10], gate channel x [-5, 0] y [33, 37].
    Mold {
        name: "z_mold",
        outline: &[
            [15.0, 0.0],
            [40.0, 0.0],
            [40.0, 10.0],
            [25.0, 10.0],
            [25.0, 40.0],
            [0.0, 40.0],
            [0.0, 37.0],
            [-5.0, 37.0],
            [-5.0, 33.0],
            [0.0, 33.0],
            [0.0, 30.0],
            [15.0, 30.0],
        ],
        gate: "rect:-5,33,0:-5,37,2",
    },
];

const THICKNESS: f64 = 2.0;

pub fn main(_args: &[String]) -> anyhow::Result<()> {
    for m in MOLDS {
        let (verts, tris) = extrude(m.outline, THICKNESS);
        let volume = polygon_area(m.outline) * THICKNESS;
        write_stl(
            &Path::new("molds").join(format!("{}.stl", m.name)),
            &verts,
            &tris,
        )?;
        write_obj(
            &Path::new("molds").join(format!("{}.obj", m.name)),
            m.name,
            &verts,
            &tris,
        )?;
        println!(
            "molds/{0}.stl, molds/{0}.obj: {1} triangles, volume {volume} mm^3, gate {2}",
            m.name,
            tris.len(),
            m.gate
        );
    }
    Ok(())
}

/// Twice the signed area of a polygon (positive counter-clockwise), halved.
fn polygon_area(p: &[[f64; 2]]) -> f64 {
    0.5 * (0..p.len())
        .map(|i| {
            let (a, b) = (p[i], p[(i + 1) % p.len()]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
}

/// Ear clipping of a simple counter-clockwise polygon.
fn triangulate(p: &[[f64; 2]]) -> Vec<[usize; 3]> {
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut idx: Vec<usize> = (0..p.len()).collect();
    let mut out = Vec::new();
    while idx.len() > 3 {
        let n = idx.len();
        let ear = (0..n)
            .find(|&i| {
                let (a, b, c) = (idx[(i + n - 1) % n], idx[i], idx[(i + 1) % n]);
                if cross(p[a], p[b], p[c]) <= 0.0 {
                    return false; // reflex or flat
                }
                idx.iter().all(|&q| {
                    q == a || q == b || q == c || {
                        let s = [
                            cross(p[a], p[b], p[q]),
                            cross(p[b], p[c], p[q]),
                            cross(p[c], p[a], p[q]),
                        ];
                        !(s.iter().all(|&v| v >= 0.0))
                    }
                })
            })
            .expect("a simple polygon always has an ear");
        out.push([idx[(ear + n - 1) % n], idx[ear], idx[(ear + 1) % n]]);
        idx.remove(ear);
    }
    out.push([idx[0], idx[1], idx[2]]);
    out
}

/// The closed, outward-oriented surface of `outline` extruded over z in [0, h].
fn extrude(outline: &[[f64; 2]], h: f64) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    assert!(
        polygon_area(outline) > 0.0,
        "outlines are counter-clockwise"
    );
    let n = outline.len();
    let mut verts: Vec<[f64; 3]> = outline.iter().map(|p| [p[0], p[1], 0.0]).collect();
    verts.extend(outline.iter().map(|p| [p[0], p[1], h]));
    let mut tris = Vec::new();
    for t in triangulate(outline) {
        let t = t.map(|i| i as u32);
        tris.push([t[0], t[2], t[1]]); // bottom, facing -z
        tris.push([t[0] + n as u32, t[1] + n as u32, t[2] + n as u32]); // top, facing +z
    }
    for i in 0..n as u32 {
        let j = (i + 1) % n as u32;
        let (a, b, c, d) = (i, j, j + n as u32, i + n as u32);
        tris.push([a, b, c]);
        tris.push([a, c, d]);
    }
    (verts, tris)
}

fn write_stl(path: &Path, v: &[[f64; 3]], tris: &[[u32; 3]]) -> anyhow::Result<()> {
    let mut out = Vec::with_capacity(84 + 50 * tris.len());
    let mut header = [b' '; 80];
    let text = b"sprue mold, mm, written by cargo xtask molds";
    header[..text.len()].copy_from_slice(text);
    out.extend_from_slice(&header);
    out.extend_from_slice(&(tris.len() as u32).to_le_bytes());
    for t in tris {
        let [a, b, c] = t.map(|i| v[i as usize]);
        let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let w = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let n = [
            u[1] * w[2] - u[2] * w[1],
            u[2] * w[0] - u[0] * w[2],
            u[0] * w[1] - u[1] * w[0],
        ];
        let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        for x in n.iter().map(|c| c / l).chain(a).chain(b).chain(c) {
            out.extend_from_slice(&(x as f32).to_le_bytes());
        }
        out.extend_from_slice(&[0, 0]);
    }
    std::fs::write(path, out)?;
    Ok(())
}

fn write_obj(path: &Path, name: &str, v: &[[f64; 3]], tris: &[[u32; 3]]) -> anyhow::Result<()> {
    let mut s = format!("# sprue mold {name}, mm, written by cargo xtask molds\no {name}\n");
    for p in v {
        let _ = writeln!(s, "v {} {} {}", p[0], p[1], p[2]);
    }
    for t in tris {
        let _ = writeln!(s, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    std::fs::write(path, s)?;
    Ok(())
}

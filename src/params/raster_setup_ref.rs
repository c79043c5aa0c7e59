//! The setup as it was before it was made fast (one thread, the projection's constants and
//! every clip plane evaluated per triangle vertex, a `Vec` per clipping step), kept verbatim as
//! the reference the fast [`super::setup_with_bits`] is held to bit for bit.

use anyhow::{bail, Result};

use super::*;

pub(super) fn to_clip(scene: &Scene, frame: &[[f64; 3]; 3], p: [f64; 3]) -> [f64; 4] {
    let (w, h) = (scene.width as f64, scene.height as f64);
    let aspect = w / h;
    let (n, f) = (scene.near, scene.far);
    match scene.projection {
        Projection::Screen => [p[0], p[1], p[2], 1.0],
        Projection::Perspective(fov) => {
            let e = sub(p, scene.eye);
            let (xe, ye, ze) = (dot(e, frame[0]), dot(e, frame[1]), dot(e, frame[2]));
            let t = (fov.to_radians() / 2.0).tan();
            [xe / (t * aspect), ye / t, f / (f - n) * (ze - n), ze]
        }
        Projection::Ortho(half) => {
            let e = sub(p, scene.eye);
            let (xe, ye, ze) = (dot(e, frame[0]), dot(e, frame[1]), dot(e, frame[2]));
            [xe / (half * aspect), ye / half, (ze - n) / (f - n), 1.0]
        }
    }
}

fn to_clip_err(scene: &Scene, p: [f64; 3]) -> f64 {
    let (w, h) = (scene.width as f64, scene.height as f64);
    let aspect = w / h;
    let (n, f) = (scene.near, scene.far);
    let big = |v: [f64; 3]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let r = big(p) + big(scene.eye);
    let s = match scene.projection {
        Projection::Screen => return 0.0,
        Projection::Perspective(fov) => {
            let t = (fov.to_radians() / 2.0).tan();
            (1.0 / (t * aspect)).max(1.0 / t).max(f / (f - n)).max(1.0)
        }
        Projection::Ortho(half) => (1.0 / (half * aspect)).max(1.0 / half).max(1.0 / (f - n)),
    };
    16.0 * EPS64 * s * (2.0 * r + n)
}

pub(super) fn setup_with_bits(mesh: &Mesh, scene: &Scene, bits: u32) -> Result<Vec<RasterTri>> {
    mesh.validate()?;
    check_attributes(mesh)?;
    scene.validate()?;
    let frame = if scene.projection == Projection::Screen {
        [[0.0; 3]; 3]
    } else {
        scene.frame()?
    };
    let [ax, bx, ay, by] = viewport(scene);
    let ss = scene.supersample;
    let (w, h) = (scene.width as f64, scene.height as f64);
    let mut out = Vec::new();
    for (k, t) in mesh.indices.iter().enumerate() {
        let poly: Vec<ClipVertex> = t
            .iter()
            .map(|&i| {
                let i = i as usize;
                let p = mesh.positions[i].map(|c| c as f64);
                let (n, uv) = (mesh.normals[i], mesh.uvs[i]);
                ClipVertex {
                    c: to_clip(scene, &frame, p),
                    edge: true,
                    err: to_clip_err(scene, p),
                    a: [
                        uv[0] as f64,
                        uv[1] as f64,
                        n[0] as f64,
                        n[1] as f64,
                        n[2] as f64,
                        p[0],
                        p[1],
                        p[2],
                    ],
                }
            })
            .collect();
        // Near and far first (w > 0 after them), then the guard band.
        let mut poly = clip_polygon(poly, |c| c[2]);
        poly = clip_polygon(poly, |c| c[3] - c[2]);
        poly = clip_polygon(poly, |c| ax * c[0] + bx * c[3] + GUARD_PX * c[3]);
        poly = clip_polygon(poly, |c| (w + GUARD_PX) * c[3] - (ax * c[0] + bx * c[3]));
        poly = clip_polygon(poly, |c| ay * c[1] + by * c[3] + GUARD_PX * c[3]);
        poly = clip_polygon(poly, |c| (h + GUARD_PX) * c[3] - (ay * c[1] + by * c[3]));
        if poly.len() < 3 {
            continue;
        }
        for v in &poly {
            let moved = screen_uncertainty(&v.c, v.err, ax, ay);
            if moved > ss as f64 / ONE as f64 {
                let (i, axis, value) = t
                    .iter()
                    .flat_map(|&i| {
                        let p = mesh.positions[i as usize];
                        (0..3).map(move |a| (i, a, p[a]))
                    })
                    .fold(
                        (0, 0, 0.0f32),
                        |m, x| if x.2.abs() > m.2.abs() { x } else { m },
                    );
                bail!(
                    "triangle {k} (vertices {}, {}, {}): its coordinates are too large for the \
                     setup's f64 clipping and projection: vertex {i}'s {} = {value:e} leaves a \
                     screen vertex uncertain by {moved:.3e} pixels, more than the 1/256-pixel \
                     snapping step; scale the mesh down or bring it nearer the origin",
                    t[0],
                    t[1],
                    t[2],
                    ["x", "y", "z"][axis],
                );
            }
        }
        let lo = -GUARD_PX * ONE as f64;
        let screen: Vec<([i32; 2], f64, f64, [f64; 8])> = poly
            .iter()
            .map(|v| {
                let iw = 1.0 / v.c[3];
                let x = snap_scaled_bits(ax * v.c[0] * iw + bx, ss, bits)
                    .clamp(lo as i64, ((w + GUARD_PX) * ONE as f64) as i64);
                let y = snap_scaled_bits(ay * v.c[1] * iw + by, ss, bits)
                    .clamp(lo as i64, ((h + GUARD_PX) * ONE as f64) as i64);
                ([x as i32, y as i32], (v.c[2] * iw).clamp(0.0, 1.0), iw, v.a)
            })
            .collect();
        // Which edges of each fan triangle (0, i, i + 1) are the polygon's own.
        let on_mesh: Vec<bool> = poly.iter().map(|v| v.edge).collect();
        let m = screen.len();
        for i in 1..m - 1 {
            let mut tri = [screen[0], screen[i], screen[i + 1]];
            let mut edges = [
                i == 1 && on_mesh[0],
                on_mesh[i],
                i + 1 == m - 1 && on_mesh[m - 1],
            ];
            let a = area([tri[0].0, tri[1].0, tri[2].0]);
            if a == 0 {
                continue;
            }
            let front = a < 0;
            match scene.cull {
                Cull::Back if !front => continue,
                Cull::Front if front => continue,
                _ => {}
            }
            if a < 0 {
                // (0, 2, 1): edges 0 -> 2, 2 -> 1, 1 -> 0.
                tri.swap(1, 2);
                edges = [edges[2], edges[1], edges[0]];
            }
            if let Some(mut r) = record(&tri, k as u32, scene) {
                r.edges = edges
                    .iter()
                    .enumerate()
                    .map(|(e, &on)| u32::from(on) << e)
                    .sum();
                out.push(r);
            }
        }
    }
    Ok(out)
}

fn record(tri: &[([i32; 2], f64, f64, [f64; 8]); 3], k: u32, scene: &Scene) -> Option<RasterTri> {
    let v = [tri[0].0, tri[1].0, tri[2].0];
    // Pixels whose centre px * 256 + 128 lies in [min, max].
    let lo = |m: i32| {
        (m as i64 - ONE / 2).div_euclid(ONE) + i64::from((m as i64 - ONE / 2).rem_euclid(ONE) != 0)
    };
    let hi = |m: i32| (m as i64 - ONE / 2).div_euclid(ONE);
    let xs = v.map(|c| c[0]);
    let ys = v.map(|c| c[1]);
    let x0 = lo(*xs.iter().min()?).max(0);
    let y0 = lo(*ys.iter().min()?).max(0);
    let x1 = hi(*xs.iter().max()?).min(scene.width as i64 - 1);
    let y1 = hi(*ys.iter().max()?).min(scene.height as i64 - 1);
    if x0 > x1 || y0 > y1 {
        return None;
    }
    let a = area(v) as f64;
    let (dx1, dy1) = ((v[1][0] - v[0][0]) as f64, (v[1][1] - v[0][1]) as f64);
    let (dx2, dy2) = ((v[2][0] - v[0][0]) as f64, (v[2][1] - v[0][1]) as f64);
    let (dz1, dz2) = (tri[1].1 - tri[0].1, tri[2].1 - tri[0].1);
    let zdx = (dz1 * dy2 - dz2 * dy1) / a;
    let zdy = (dz2 * dx1 - dz1 * dx2) / a;
    let f = |x: f64| x as f32;
    Some(RasterTri {
        v,
        bbox: [x0 as i32, y0 as i32, x1 as i32, y1 as i32],
        zplane: [f(tri[0].1), f(zdx), f(zdy)],
        id: k,
        q: tri.map(|t| f(t.2)),
        uv: tri.map(|t| [f(t.3[0]), f(t.3[1])]),
        normal: tri.map(|t| [f(t.3[2]), f(t.3[3]), f(t.3[4])]),
        pos: tri.map(|t| [f(t.3[5]), f(t.3[6]), f(t.3[7])]),
        edges: 0b111,
    })
}

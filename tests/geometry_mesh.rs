//! Mesh loading and validation: every defect is reported with its count.

use cloudref::geometry::generate::{box_mesh, icosphere};
use cloudref::geometry::{Bvh, Mesh, Ray};
use cloudref::scene::Scene;
use glam::Vec3;

fn tmpdir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("cloudref-mesh-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn obj_round_trip_welds_and_fixes_inward_normals_through_a_scene() {
    let dir = tmpdir("obj");
    let mut m = box_mesh(
        Vec3::new(-100.0, 900.0, -100.0),
        Vec3::new(100.0, 1100.0, 100.0),
    );
    m.flip(); // inward normals: the loader must turn them outward
    m.write_obj(&dir.join("cube.obj")).unwrap();
    // Duplicate the positions per face (as exporters with UV seams do).
    let text = std::fs::read_to_string(dir.join("cube.obj")).unwrap();
    let mut dup = String::new();
    let verts: Vec<&str> = text.lines().filter(|l| l.starts_with("v ")).collect();
    let mut k = 0;
    for l in text.lines().filter(|l| l.starts_with("f ")) {
        let idx: Vec<usize> = l[2..]
            .split_whitespace()
            .map(|s| s.parse().unwrap())
            .collect();
        for i in &idx {
            dup.push_str(verts[i - 1]);
            dup.push('\n');
        }
        dup.push_str(&format!("f {} {} {}\n", k + 1, k + 2, k + 3));
        k += 3;
    }
    std::fs::write(dir.join("dup.obj"), dup).unwrap();
    std::fs::write(
        dir.join("s.toml"),
        "[cloud]\nshape = \"mesh\"\nmesh = \"dup.obj\"\nscale = 2.0\n",
    )
    .unwrap();
    let s = Scene::load(dir.join("s.toml")).unwrap();
    let (mesh, warnings) = cloudref::scene::scene_mesh(&s, 0.0).unwrap();
    assert!(warnings.is_empty());
    assert_eq!(mesh.positions.len(), 8, "welded");
    let r = mesh.validate();
    assert!(r.is_closed_and_consistent());
    assert!(
        (r.signed_volume - 400.0f64.powi(3)).abs() < 1.0,
        "{}",
        r.signed_volume
    );
    let bvh = Bvh::build(&mesh);
    let h = bvh
        .closest_hit(
            &Ray::new(Vec3::new(0.0, 2000.0, -1000.0), Vec3::Z),
            f32::INFINITY,
        )
        .unwrap();
    assert!(h.entering && h.normal.dot(Vec3::Z) < -0.99);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn defects_are_counted_and_rejected_with_a_fix() {
    let p = std::path::Path::new("cloud.obj");
    // Open: one triangle missing → 3 open edges.
    let mut m = icosphere(Vec3::ZERO, 1.0, 1);
    m.triangles.pop();
    let r = m.validate();
    assert_eq!(r.open_edges, 3);
    let e = m.clone().validate_closed(p).unwrap_err().to_string();
    assert!(
        e.contains("cloud.obj: mesh: mesh is not watertight: 3 open edges") && e.contains("fix:"),
        "{e}"
    );
    // Inconsistent winding: one triangle flipped → its 3 edges.
    let mut m = icosphere(Vec3::ZERO, 1.0, 1);
    m.triangles[5].swap(1, 2);
    assert_eq!(m.validate().inconsistent_edges, 3);
    let e = m.validate_closed(p).unwrap_err().to_string();
    assert!(e.contains("inconsistent winding: 3 edges"), "{e}");
    // Non-finite coordinates.
    let mut m = icosphere(Vec3::ZERO, 1.0, 1);
    m.positions[3].x = f32::NAN;
    m.positions[4].y = f32::INFINITY;
    let e = m.validate_closed(p).unwrap_err().to_string();
    assert!(
        e.contains("2 vertices have NaN or infinite coordinates"),
        "{e}"
    );
    // Bad indices.
    let mut m = icosphere(Vec3::ZERO, 1.0, 0);
    m.triangles[0][0] = 99;
    assert_eq!(m.validate().bad_indices, 1);
    // Non-manifold: the same triangle twice (with a consistent copy).
    let mut m = icosphere(Vec3::ZERO, 1.0, 1);
    let t = m.triangles[0];
    m.triangles.push(t);
    m.triangles.push([t[0], t[2], t[1]]);
    assert_eq!(m.validate().non_manifold_edges, 3);
    // Empty.
    assert!(Mesh::default().validate_closed(p).is_err());
}

#[test]
fn degenerate_triangles_are_a_named_warning() {
    // A closed box plus one zero-area triangle (a, a, b): split the edge
    // a–b at its midpoint in both adjacent triangles, so the sliver's two
    // uses of a–b (one each way) keep the mesh closed and consistent.
    let mut m = box_mesh(Vec3::ZERO, Vec3::ONE);
    let [a, b, c] = m.triangles[0];
    let (pa, pb) = (m.positions[a as usize], m.positions[b as usize]);
    m.positions.push((pa + pb) * 0.5);
    let mid = (m.positions.len() - 1) as u32;
    // Split triangle 0 at the midpoint of edge a-b; the neighbour across a-b
    // is split the same way so the mesh stays closed. Find it.
    let nb = m
        .triangles
        .iter()
        .position(|t| (0..3).any(|k| t[k] == b && t[(k + 1) % 3] == a))
        .unwrap();
    let t = m.triangles[nb];
    let k = (0..3).find(|&k| t[k] == b).unwrap();
    let other = t[(k + 2) % 3];
    m.triangles[0] = [a, mid, c];
    m.triangles.push([mid, b, c]);
    m.triangles[nb] = [b, mid, other];
    m.triangles.push([mid, a, other]);
    // Now a zero-area triangle: a vertex repeated.
    m.triangles.push([a, a, b]);
    let r = m.validate();
    assert_eq!(r.degenerate_triangles, 1);
    let w = r.warnings();
    assert_eq!(w.len(), 1);
    assert!(w[0].starts_with("degenerate-triangles: 1"), "{w:?}");
}

#[test]
fn a_hole_is_repaired_in_crossings_and_counted() {
    // Remove one triangle of a sphere: a ray that enters the far side and
    // leaves through the hole sees an entry without exit. The repair drops
    // the dangling entry, keeps the list alternating and reports it. (A ray
    // entering through the hole sees a lone exit, which is indistinguishable
    // from a ray starting inside, so it is kept.)
    let mut m = icosphere(Vec3::ZERO, 10.0, 2);
    let [a, b, c] = m.corners(0);
    let centroid = (a + b + c) / 3.0;
    m.triangles.remove(0);
    let bvh = Bvh::build(&m);
    let mut out = Vec::new();
    let o = -centroid * 3.0;
    let repaired = bvh.crossings(&Ray::new(o, centroid.normalize()), &mut out);
    assert_eq!(repaired, 1);
    assert!(out.is_empty(), "{out:?}");
    let repaired = bvh.crossings(&Ray::new(centroid * 3.0, -centroid.normalize()), &mut out);
    assert_eq!(repaired, 0);
    assert_eq!(out.len(), 1);
    assert!(!out[0].entering);
}

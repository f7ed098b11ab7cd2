//! Round trips of the mesh, cloud and trajectory formats, and the layout
//! details other tools depend on.

use f2e_geom::{PointCloud, Se3, So3, TriangleMesh, Vec3};
use f2e_io::*;
use std::path::{Path, PathBuf};

/// An octahedron with radius 12 mm, normals and colours.
fn octahedron() -> TriangleMesh {
    let r = 0.012;
    let vertices = vec![
        Vec3::new(r, 0.0, 0.0),
        Vec3::new(-r, 0.0, 0.0),
        Vec3::new(0.0, r, 0.0),
        Vec3::new(0.0, -r, 0.0),
        Vec3::new(0.0, 0.0, r),
        Vec3::new(0.0, 0.0, -r) + Vec3::new(0.001, 0.002, 0.0),
    ];
    let triangles = vec![
        [0, 2, 4],
        [2, 1, 4],
        [1, 3, 4],
        [3, 0, 4],
        [2, 0, 5],
        [1, 2, 5],
        [3, 1, 5],
        [0, 3, 5],
    ];
    let mut m = TriangleMesh::new(vertices, triangles);
    m.compute_vertex_normals();
    m.colors = Some(
        (0..6)
            .map(|i| [i as f32 / 5.0, 1.0 - i as f32 / 5.0, 0.2])
            .collect(),
    );
    m
}

fn close(a: &Vec3, b: &Vec3, tol: f64) -> bool {
    (a - b).norm() <= tol
}

fn tmp(name: &str) -> (tempfile::TempDir, PathBuf) {
    let d = tempfile::tempdir().expect("tempdir");
    let p = d.path().join(name);
    (d, p)
}

#[test]
fn ply_mesh_round_trips_binary_and_ascii() {
    let m = octahedron();
    for binary in [true, false] {
        let (_d, p) = tmp("m.ply");
        write_ply_mesh(&p, &m, binary).expect("write");
        let header = std::fs::read(&p).expect("read");
        let text = String::from_utf8_lossy(&header)
            .split("end_header")
            .next()
            .unwrap_or("")
            .to_string();
        assert!(
            text.contains("property list uchar int vertex_indices"),
            "{text}"
        );
        assert!(text.contains("property uchar red"));
        let got = read_ply_mesh(&p).expect("read");
        assert_eq!(got.triangles, m.triangles);
        for (a, b) in got.vertices.iter().zip(&m.vertices) {
            assert!(close(a, b, 1e-8));
        }
        let (gn, mn) = (
            got.normals.expect("normals"),
            m.normals.clone().expect("normals"),
        );
        assert!(gn.iter().zip(&mn).all(|(a, b)| close(a, b, 1e-6)));
        let (gc, mc) = (
            got.colors.expect("colors"),
            m.colors.clone().expect("colors"),
        );
        assert!(
            gc.iter()
                .zip(&mc)
                .all(|(a, b)| (0..3).all(|k| (a[k] - b[k]).abs() <= 0.5 / 255.0 + 1e-6))
        );
    }
}

#[test]
fn ply_cloud_round_trips_and_reads_big_endian_doubles_and_polygons() {
    let cloud = PointCloud {
        points: vec![Vec3::new(0.1, 0.2, 0.3), Vec3::new(-1.0, 2.5, 1e-3)],
        normals: None,
        colors: Some(vec![[1.0, 0.0, 0.5]; 2]),
    };
    for binary in [true, false] {
        let (_d, p) = tmp("c.ply");
        write_ply_cloud(&p, &cloud, binary).expect("write");
        let got = read_ply_cloud(&p).expect("read");
        assert_eq!(got.points.len(), 2);
        assert!(
            got.points
                .iter()
                .zip(&cloud.points)
                .all(|(a, b)| close(a, b, 1e-6))
        );
        assert!(got.normals.is_none());
    }
    // Big-endian doubles, an extra property and a quad.
    let mut b = b"ply\nformat binary_big_endian 1.0\nelement vertex 4\nproperty double x\nproperty double y\nproperty double z\nproperty float quality\nelement face 1\nproperty list uchar uint vertex_indices\nend_header\n".to_vec();
    for v in [
        [0.0f64, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    ] {
        for x in v {
            b.extend(x.to_be_bytes());
        }
        b.extend(0.5f32.to_be_bytes());
    }
    b.push(4);
    for i in 0u32..4 {
        b.extend(i.to_be_bytes());
    }
    let m = f2e_io::ply::parse_ply_mesh(Path::new("q.ply"), &b).expect("parse");
    assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    assert_eq!(m.vertices[2], Vec3::new(1.0, 1.0, 0.0));
}

#[test]
fn stl_round_trips_in_millimetres_and_welds() {
    let m = octahedron();
    let (_d, p) = tmp("m.stl");
    write_stl(&p, &m).expect("write");
    let bytes = std::fs::read(&p).expect("read");
    assert_eq!(bytes.len(), 84 + 50 * 8);
    // The first corner of the first triangle is vertex 0 in mm.
    let x = f32::from_le_bytes([bytes[96], bytes[97], bytes[98], bytes[99]]);
    assert!((x - 12.0).abs() < 1e-5, "{x}");
    let got = read_stl(&p).expect("read");
    assert_eq!(got.vertices.len(), 6, "welded");
    assert_eq!(got.triangles.len(), 8);
    for t in 0..8 {
        let (a, b) = (got.triangle_vertices(t), m.triangle_vertices(t));
        assert!((0..3).all(|k| close(&a[k], &b[k], 1e-8)));
    }
    assert!((got.signed_volume_m3() - m.signed_volume_m3()).abs() < 1e-12);
    // ASCII STL.
    let ascii = "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 10 0 0\nvertex 0 10 0\nendloop\nendfacet\nendsolid t\n";
    let a = f2e_io::stl::parse_stl(Path::new("a.stl"), ascii.as_bytes()).expect("ascii");
    assert_eq!(a.triangles.len(), 1);
    assert!(close(&a.vertices[1], &Vec3::new(0.01, 0.0, 0.0), 1e-12));
    assert!(f2e_io::stl::parse_stl(Path::new("b.stl"), &bytes[..bytes.len() - 1]).is_err());
}

#[test]
fn threemf_round_trips_two_objects() {
    let m = octahedron();
    let small = m.transformed(&Se3::from_translation(Vec3::new(0.05, 0.0, 0.0)));
    let (_d, p) = tmp("m.3mf");
    write_3mf(&p, &[("earplug & <cap>", &m), ("mould", &small)]).expect("write");
    let got = read_3mf(&p).expect("read");
    assert_eq!(got.len(), 2);
    for (g, w) in got.iter().zip([&m, &small]) {
        assert_eq!(g.triangles, w.triangles);
        assert!(
            g.vertices
                .iter()
                .zip(&w.vertices)
                .all(|(a, b)| close(a, b, 1e-8))
        );
    }
    // The package layout slicers expect.
    let mut zip = zip::ZipArchive::new(std::fs::File::open(&p).expect("open")).expect("zip");
    for name in ["[Content_Types].xml", "_rels/.rels", "3D/3dmodel.model"] {
        assert!(zip.by_name(name).is_ok(), "{name}");
    }
    let mut model = String::new();
    std::io::Read::read_to_string(
        &mut zip.by_name("3D/3dmodel.model").expect("model"),
        &mut model,
    )
    .expect("read");
    assert!(model.contains("unit=\"millimeter\""));
    assert!(model.contains("x=\"12\""), "vertices in mm");
    assert!(f2e_io::threemf::parse_3mf(Path::new("x.3mf"), b"PK not a zip").is_err());
}

#[test]
fn obj_reads_polygons_slashes_and_negative_indices() {
    let text = "# cube face\nv 0 0 0\nv 1 0 0\nv 1 1 0 0.5 0.5 0.5\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1 4//1\nf -4/1 -2/1/1 -1\n";
    let m = f2e_io::obj::parse_obj(Path::new("a.obj"), text).expect("parse");
    assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3], [0, 2, 3]]);
    assert!(m.colors.is_none(), "colours only when every vertex has one");
    assert!(f2e_io::obj::parse_obj(Path::new("a.obj"), "v 0 0 0\nf 1 2 3\n").is_err());
}

fn poses() -> Vec<(f64, Se3)> {
    (0..5)
        .map(|i| {
            let t = i as f64 * 0.1;
            (
                1_700_000_000.0 + t,
                Se3::new(
                    So3::from_rpy(0.1 * t, -0.2, 3.0 - t),
                    Vec3::new(t, 0.3, -0.25 * t),
                ),
            )
        })
        .collect()
}

#[test]
fn tum_round_trips() {
    let want = poses();
    let (_d, p) = tmp("t.tum");
    write_tum(&p, &want).expect("write");
    let got = read_tum(&p).expect("read");
    assert_eq!(got.len(), want.len());
    for ((tg, pg), (tw, pw)) in got.iter().zip(&want) {
        assert!((tg - tw).abs() < 1e-6);
        assert!((pg.inverse() * *pw).log().norm() < 1e-8);
    }
    let err = f2e_io::tum::parse_tum(Path::new("t.tum"), "0 1 2 3 0 0 0\n").expect_err("7 values");
    assert!(err.to_string().contains("line 1"));
}

#[test]
fn groundtruth_round_trips() {
    let d = tempfile::tempdir().expect("tempdir");
    assert!(read_groundtruth(d.path()).expect("none").is_none());
    let truth =
        serde_json::json!({"clock_offset_ns": 1234, "gyro_bias_radps": [0.001, 0.0, -0.002]});
    write_groundtruth(d.path(), &poses(), &octahedron(), None, &truth).expect("write");
    let gt = read_groundtruth(d.path()).expect("read").expect("some");
    assert_eq!(gt.world_from_camera.len(), 5);
    assert_eq!(gt.truth, truth);
    assert_eq!(gt.surface.expect("surface").triangles.len(), 8);
    assert!(gt.occluders.is_none());
    // A card beside the skin reads back as an occluder.
    write_groundtruth(
        d.path(),
        &poses(),
        &octahedron(),
        Some(&octahedron()),
        &truth,
    )
    .expect("write");
    let gt = read_groundtruth(d.path()).expect("read").expect("some");
    assert_eq!(gt.occluders.expect("card").triangles.len(), 8);
}

/// evo (the reference trajectory tool) must read our TUM files.
#[test]
fn evo_reads_our_tum_files() {
    let ws = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../..");
    let python = std::env::var("F2E_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|_| ws.join("bench/.venv/bin/python"));
    let require = std::env::var("F2E_REQUIRE_EXTERNAL").is_ok_and(|v| v == "1");
    if !python.exists() {
        assert!(
            !require,
            "F2E_REQUIRE_EXTERNAL=1 but {} is missing",
            python.display()
        );
        println!("skipped: no python at {}", python.display());
        return;
    }
    let (_d, p) = tmp("t.tum");
    write_tum(&p, &poses()).expect("write");
    let script = "import sys\nfrom evo.tools import file_interface\nt = file_interface.read_tum_trajectory_file(sys.argv[1])\nprint(t.num_poses, '%.6f' % t.positions_xyz[4][0], '%.6f' % t.orientations_quat_wxyz[2][0])\n";
    let out = std::process::Command::new(&python)
        .args(["-c", script])
        .arg(&p)
        .output()
        .expect("run python");
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !require && err.contains("No module named"),
            "evo failed: {err}"
        );
        println!("skipped: evo not installed");
        return;
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let want = poses();
    let w = want[2].1.rotation.to_xyzw()[3];
    assert_eq!(
        text.trim(),
        format!("5 {:.6} {:.6}", want[4].1.translation.x, w)
    );
}

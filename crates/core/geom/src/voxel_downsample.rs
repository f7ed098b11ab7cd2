//! Voxel-grid downsampling with Open3D's semantics: one point per occupied
//! voxel, the mean of its points (and of their normals and colours).

use crate::error::GeomError;
use crate::point_cloud::PointCloud;
use crate::types::Vec3;
use std::collections::HashMap;

/// Averages the points in each voxel of edge `voxel_size_m`. Output order is
/// deterministic (sorted by voxel key). Normals are averaged and renormalised.
/// Non-finite points are dropped.
pub fn voxel_downsample(cloud: &PointCloud, voxel_size_m: f64) -> Result<PointCloud, GeomError> {
    if !(voxel_size_m.is_finite() && voxel_size_m > 0.0) {
        return Err(GeomError::InvalidParameter(format!(
            "voxel size {voxel_size_m} m must be > 0"
        )));
    }
    cloud.validate().or_else(|e| match e {
        GeomError::NonFinite(_) => Ok(()),
        other => Err(other),
    })?;
    #[derive(Default)]
    struct Acc {
        p: Vec3,
        n: Vec3,
        c: [f64; 3],
        count: u32,
    }
    let mut cells: HashMap<[i64; 3], Acc> = HashMap::new();
    for (i, p) in cloud.points.iter().enumerate() {
        if !p.iter().all(|x| x.is_finite()) {
            continue;
        }
        let key = [
            (p.x / voxel_size_m).floor() as i64,
            (p.y / voxel_size_m).floor() as i64,
            (p.z / voxel_size_m).floor() as i64,
        ];
        let a = cells.entry(key).or_default();
        a.p += p;
        if let Some(n) = &cloud.normals {
            a.n += n[i];
        }
        if let Some(c) = &cloud.colors {
            for (acc, v) in a.c.iter_mut().zip(c[i]) {
                *acc += v as f64;
            }
        }
        a.count += 1;
    }
    let mut keyed: Vec<([i64; 3], Acc)> = cells.into_iter().collect();
    keyed.sort_unstable_by_key(|(k, _)| *k);
    let mut out =
        PointCloud::from_points(keyed.iter().map(|(_, a)| a.p / a.count as f64).collect());
    if cloud.normals.is_some() {
        out.normals = Some(
            keyed
                .iter()
                .map(|(_, a)| {
                    let len = a.n.norm();
                    if len > 1e-12 { a.n / len } else { Vec3::z() }
                })
                .collect(),
        );
    }
    if cloud.colors.is_some() {
        out.colors = Some(
            keyed
                .iter()
                .map(|(_, a)| {
                    let n = a.count as f64;
                    [
                        (a.c[0] / n) as f32,
                        (a.c[1] / n) as f32,
                        (a.c[2] / n) as f32,
                    ]
                })
                .collect(),
        );
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn averages_within_voxels() {
        let cloud = PointCloud {
            points: vec![
                Vec3::new(0.1, 0.1, 0.1),
                Vec3::new(0.3, 0.3, 0.3),
                Vec3::new(1.5, 0.0, 0.0),
                Vec3::new(f64::NAN, 0.0, 0.0),
            ],
            normals: None,
            colors: Some(vec![[0.0; 3], [1.0; 3], [0.5; 3], [0.0; 3]]),
        };
        let d = voxel_downsample(&cloud, 1.0).unwrap();
        assert_eq!(d.len(), 2);
        assert_relative_eq!(d.points[0], Vec3::new(0.2, 0.2, 0.2));
        assert_eq!(d.colors.as_ref().unwrap()[0], [0.5; 3]);
        assert!(voxel_downsample(&cloud, 0.0).is_err());
    }

    #[test]
    fn is_deterministic() {
        let pts: Vec<Vec3> = (0..500)
            .map(|i| {
                Vec3::new(
                    (i as f64 * 0.37).sin(),
                    (i as f64 * 0.11).cos(),
                    i as f64 * 1e-3,
                )
            })
            .collect();
        let c = PointCloud::from_points(pts);
        assert_eq!(
            voxel_downsample(&c, 0.05).unwrap(),
            voxel_downsample(&c, 0.05).unwrap()
        );
    }
}

//! Terrain as a set of planes (DESIGN §10): each plane has a height, a pitch and a
//! roll about a point; a query point's terrain is the highest plane at its (x, y),
//! so a ramp is a flat plane plus an inclined one and a step edge is two heights.
//! Queries loop over the planes and allocate nothing.

use nalgebra::{Vector2, Vector3};

use super::error::PlantError;

/// One infinite plane `z = height + tan(pitch) (x − ox) + tan(roll) (y − oy)`.
///
/// Pitch makes the plane rise along +x (a ramp ahead of a robot facing +x), roll
/// along +y (a side slope). The slopes are the tangents, so the inclination along
/// each axis is exactly the angle given.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    origin: Vector3<f64>,
    normal: Vector3<f64>,
    slope: Vector2<f64>,
}

impl Plane {
    /// A plane through `(origin.x, origin.y, height)` with the given pitch and roll (rad).
    pub fn new(height: f64, pitch: f64, roll: f64, origin: Vector2<f64>) -> Result<Plane, PlantError> {
        if ![height, pitch, roll, origin.x, origin.y].iter().all(|v| v.is_finite()) {
            return Err(PlantError::BadPlane("height, pitch, roll and origin must be finite"));
        }
        let lim = 80f64.to_radians();
        if pitch.abs() > lim || roll.abs() > lim {
            return Err(PlantError::BadPlane("pitch and roll must be within ±80°"));
        }
        let slope = Vector2::new(pitch.tan(), roll.tan());
        let normal = Vector3::new(-slope.x, -slope.y, 1.0).normalize();
        Ok(Plane {
            origin: Vector3::new(origin.x, origin.y, height),
            normal,
            slope,
        })
    }

    /// Horizontal ground at `height`.
    pub fn flat(height: f64) -> Plane {
        Plane {
            origin: Vector3::new(0.0, 0.0, height),
            normal: Vector3::z(),
            slope: Vector2::zeros(),
        }
    }

    /// The plane through `point` with upward normal `normal` (any length but zero).
    pub fn from_point_normal(point: Vector3<f64>, normal: Vector3<f64>) -> Result<Plane, PlantError> {
        let len = normal.norm();
        if !len.is_finite() || len < 1e-12 {
            return Err(PlantError::ZeroNormal);
        }
        if !point.iter().all(|v| v.is_finite()) {
            return Err(PlantError::BadPlane("point must be finite"));
        }
        let n = normal / len;
        if n.z < 80f64.to_radians().cos() {
            return Err(PlantError::BadPlane("the normal must point up, within 80° of +z"));
        }
        Ok(Plane {
            origin: point,
            normal: n,
            slope: Vector2::new(-n.x / n.z, -n.y / n.z),
        })
    }

    /// Height of the plane at (x, y).
    #[inline]
    pub fn height_at(&self, x: f64, y: f64) -> f64 {
        self.origin.z + self.slope.x * (x - self.origin.x) + self.slope.y * (y - self.origin.y)
    }

    /// Unit upward normal.
    pub fn normal(&self) -> Vector3<f64> {
        self.normal
    }

    /// A point on the plane.
    pub fn origin(&self) -> Vector3<f64> {
        self.origin
    }
}

/// A set of planes; the surface is their upper envelope.
#[derive(Debug, Clone, PartialEq)]
pub struct Terrain {
    planes: Vec<Plane>,
}

/// The terrain under a point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TerrainPoint {
    /// Penetration depth along the normal, positive below the surface (m).
    pub depth: f64,
    /// Unit upward normal of the plane that decided.
    pub normal: Vector3<f64>,
}

impl Terrain {
    /// A terrain from planes (at least one).
    pub fn new(planes: Vec<Plane>) -> Result<Terrain, PlantError> {
        if planes.is_empty() {
            return Err(PlantError::EmptyTerrain);
        }
        Ok(Terrain { planes })
    }

    /// Horizontal ground at z = 0.
    pub fn flat() -> Terrain {
        Terrain {
            planes: vec![Plane::flat(0.0)],
        }
    }

    /// One plane through the origin rising along +x by `deg` degrees (DESIGN §10's ramp).
    pub fn pitched(deg: f64) -> Result<Terrain, PlantError> {
        Terrain::new(vec![Plane::new(0.0, deg.to_radians(), 0.0, Vector2::zeros())?])
    }

    /// One plane through the origin rising along +y by `deg` degrees (the side slope).
    pub fn rolled(deg: f64) -> Result<Terrain, PlantError> {
        Terrain::new(vec![Plane::new(0.0, 0.0, deg.to_radians(), Vector2::zeros())?])
    }

    /// The names [`Terrain::preset`] knows.
    pub const PRESETS: [&'static str; 3] = ["flat", "pitch5", "roll10"];

    /// The named presets of the CLI: `flat`, `pitch5` (5° ramp), `roll10` (10° side slope).
    pub fn preset(name: &str) -> Option<Terrain> {
        match name {
            "flat" => Some(Terrain::flat()),
            "pitch5" => Terrain::pitched(5.0).ok(),
            "roll10" => Terrain::rolled(10.0).ok(),
            _ => None,
        }
    }

    /// The planes.
    pub fn planes(&self) -> &[Plane] {
        &self.planes
    }

    /// Surface height at (x, y): the highest plane.
    pub fn height_at(&self, x: f64, y: f64) -> f64 {
        self.planes
            .iter()
            .map(|p| p.height_at(x, y))
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// Depth and normal of the highest plane at the point's (x, y). The depth is
    /// measured along that plane's normal, the distance the contact law needs.
    #[inline]
    pub fn query(&self, x: &Vector3<f64>) -> TerrainPoint {
        let mut best = &self.planes[0];
        let mut h = best.height_at(x.x, x.y);
        for p in &self.planes[1..] {
            let hp = p.height_at(x.x, x.y);
            if hp > h {
                h = hp;
                best = p;
            }
        }
        TerrainPoint {
            depth: best.normal.dot(&(best.origin - x)),
            normal: best.normal,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slopes_normals_and_envelope() {
        let p = Plane::new(0.1, 5f64.to_radians(), 0.0, Vector2::new(1.0, 0.0)).unwrap();
        assert!((p.height_at(2.0, 7.0) - (0.1 + 5f64.to_radians().tan())).abs() < 1e-15);
        let n = p.normal();
        // The normal is orthogonal to the plane's x direction.
        assert!(n.dot(&Vector3::new(1.0, 0.0, 5f64.to_radians().tan())).abs() < 1e-15);
        let q = Plane::from_point_normal(Vector3::new(1.0, 0.0, 0.1), n * 3.0).unwrap();
        assert!((q.height_at(-3.0, 2.0) - p.height_at(-3.0, 2.0)).abs() < 1e-12);
        assert_eq!(
            Plane::from_point_normal(Vector3::zeros(), Vector3::zeros()),
            Err(PlantError::ZeroNormal)
        );
        let t = Terrain::new(vec![Plane::flat(0.0), p]).unwrap();
        assert_eq!(t.height_at(0.0, 0.0), p.height_at(0.0, 0.0));
        assert_eq!(t.height_at(-5.0, 0.0), 0.0);
        let d = t.query(&Vector3::new(3.0, 0.0, 0.0));
        assert!(d.depth > 0.0 && d.normal == n);
        assert_eq!(Terrain::new(vec![]), Err(PlantError::EmptyTerrain));
    }
}

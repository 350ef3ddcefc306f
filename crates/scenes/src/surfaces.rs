//! The walls of the AFM scenes: the substrate (a plane, or the authors'
//! square of two triangles) and the tetrahedral tip on its prescribed path
//! (Eq. 25), each with its Hamaker constant (Eqs. 21-22) and its own
//! frictional contact (Eqs. 13-17); and their VTK pieces.

use crate::config::positive;
use crate::SceneError;
use contact_models::{
    FrictionParams, LudingFriction, VdwParams, WallFriction, WallHamaker, WallVdwParams,
};
use dem_core::walls::{SurfaceModel, TanhReversal, Wall, Walls};
use dem_core::Vec3;
use serde::{Deserialize, Serialize};
use std::fmt::Write;

/// Name of the substrate wall.
pub const SUBSTRATE: &str = "substrate";
/// Name of the tip wall.
pub const TIP: &str = "tip";

/// The substrate's geometry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum SubstrateShape {
    /// The infinite plane z = `substrate.z` (the paper's "static plane",
    /// and the body Eq. 21 is derived for): no edge an aggregate could
    /// hang over.
    #[default]
    Plane,
    /// The authors' example: a square of side `substrate.side` centred
    /// on the origin, made of two triangles (an aggregate wider than it
    /// hangs over its edge).
    Square,
}

/// `[substrate]`: the static plane the aggregate is deposited on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SubstrateCfg {
    /// Height of the substrate, m (paper: 0).
    pub z: f64,
    /// `plane` or `square`.
    pub shape: SubstrateShape,
    /// Side of the square substrate, m (authors' example: 7e-7).
    pub side: f64,
    /// Particle-substrate Hamaker constant, J (paper: 1e-19).
    pub hamaker: f64,
    /// Particle-substrate frictional contact (defaults to `[friction]`'s values).
    pub friction: FrictionParams,
}

impl Default for SubstrateCfg {
    fn default() -> Self {
        Self {
            z: 0.0,
            shape: SubstrateShape::Plane,
            side: 7e-7,
            hamaker: 1e-19,
            friction: FrictionParams::default(),
        }
    }
}

/// `[tip]`: the AFM tip's shape (in units of the primary radius), its path
/// (Eq. 25: z' = speed tanh(sharpness (t - reversal_time))) and its forces.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TipCfg {
    /// `tetrahedron`, the only shape: three triangular facets meeting at the apex.
    pub shape: String,
    /// Gap between the apex and the top of the indented particle, in radii (paper: 0.5).
    pub start_gap: f64,
    /// Height of the base triangle above the apex, in radii (authors' example: 5).
    pub height: f64,
    /// The base triangle's vertices, (x, y) from the apex, in radii
    /// (authors' example: (-6, -3), (6, -3), (0, 6)).
    pub base: [[f64; 2]; 3],
    /// Terminal speed of Eq. 25, m/s (paper: 1.5).
    pub speed: f64,
    /// Sharpness of the reversal in Eq. 25, 1/s (paper: 1e8).
    pub sharpness: f64,
    /// Time of the reversal in Eq. 25, s (paper: 1.08e-8).
    pub reversal_time: f64,
    /// Particle-tip Hamaker constant, J (paper: 1e-18, for rapid adhesion).
    pub hamaker: f64,
    /// Particle-tip frictional contact (defaults to `[friction]`'s values).
    pub friction: FrictionParams,
}

impl Default for TipCfg {
    fn default() -> Self {
        Self {
            shape: "tetrahedron".into(),
            start_gap: 0.5,
            height: 5.0,
            base: [[-6.0, -3.0], [6.0, -3.0], [0.0, 6.0]],
            speed: 1.5,
            sharpness: 1e8,
            reversal_time: 1.08e-8,
            hamaker: 1e-18,
            friction: FrictionParams::default(),
        }
    }
}

impl SubstrateCfg {
    /// Checks the models do not make; errors name the key.
    pub fn check(&self) -> Result<(), String> {
        if !self.z.is_finite() {
            return Err(format!("substrate.z = {}: must be finite", self.z));
        }
        if self.shape == SubstrateShape::Square {
            positive("substrate.side", self.side)?;
        }
        Ok(())
    }

    /// The substrate wall.
    pub fn wall(&self) -> Result<Wall, SceneError> {
        let w = match self.shape {
            SubstrateShape::Plane => Wall::plane(SUBSTRATE, Vec3::new(0.0, 0.0, self.z), Vec3::z()),
            SubstrateShape::Square => {
                let h = 0.5 * self.side;
                let v = [(-h, -h), (h, -h), (h, h), (-h, h)]
                    .map(|(x, y)| Vec3::new(x, y, self.z))
                    .to_vec();
                Wall::mesh(SUBSTRATE, v, vec![[0, 1, 2], [0, 2, 3]])
            }
        };
        w.map_err(|e| SceneError::input(format!("substrate: {e}")))
    }
}

impl TipCfg {
    /// Checks the models do not make; errors name the key.
    pub fn check(&self) -> Result<(), String> {
        if self.shape != "tetrahedron" {
            return Err(format!(
                "tip.shape = {:?}: the only tip is \"tetrahedron\" (three facets meeting at the apex)",
                self.shape
            ));
        }
        crate::config::nonneg("tip.start_gap", self.start_gap)?;
        positive("tip.height", self.height)?;
        for (k, [x, y]) in self.base.iter().enumerate() {
            if !(x.is_finite() && y.is_finite()) {
                return Err(format!("tip.base[{k}] = [{x}, {y}]: must be finite"));
            }
        }
        let [a, b, c] = self.base;
        let area = 0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]));
        if area.abs() < 1e-6 {
            return Err("tip.base: the three vertices are collinear (no tip)".into());
        }
        crate::config::nonneg("tip.speed", self.speed)?;
        crate::config::nonneg("tip.sharpness", self.sharpness)?;
        if !self.reversal_time.is_finite() {
            return Err(format!(
                "tip.reversal_time = {}: must be finite",
                self.reversal_time
            ));
        }
        Ok(())
    }

    /// The tip's shape.
    pub fn shape(&self) -> crate::indent::TipShape {
        crate::indent::TipShape {
            start_gap: self.start_gap,
            height: self.height,
            base: self.base,
        }
    }

    /// Its path, Eq. 25 along +z (integrated exactly).
    pub fn path(&self) -> TanhReversal {
        TanhReversal {
            direction: Vec3::z(),
            speed: self.speed,
            sharpness: self.sharpness,
            reversal: self.reversal_time,
        }
    }
}

/// A wall with the Hamaker constant `hamaker` and the friction `friction`.
pub struct WallSpec<'a> {
    /// The wall.
    pub wall: Wall,
    /// Its Hamaker constant, J (0: no attraction).
    pub hamaker: f64,
    /// Its frictional contact.
    pub friction: &'a FrictionParams,
    /// Its key in the configuration (for errors).
    pub key: &'static str,
}

/// The walls with their models: one friction model per distinct friction,
/// one Hamaker model per wall with a non-zero constant (saturation and
/// cutoff of `vdw`).
pub fn walls(specs: Vec<WallSpec<'_>>, vdw: &VdwParams) -> Result<Walls, SceneError> {
    let bad = |key: &str, e: contact_models::ParamError| {
        SceneError::input(format!("invalid parameter {key}.{e}"))
    };
    let mut models: Vec<(Box<dyn SurfaceModel>, Vec<String>)> = Vec::new();
    let mut frictions: Vec<(FrictionParams, usize)> = Vec::new();
    for s in &specs {
        // The same validation as the pairs' contact, naming the wall's section.
        LudingFriction::new(*s.friction).map_err(|e| bad(s.key, e))?;
        let name = s.wall.name().to_string();
        match frictions.iter().find(|(f, _)| f == s.friction) {
            Some(&(_, m)) => models[m].1.push(name.clone()),
            None => {
                let m = WallFriction::new(*s.friction).map_err(|e| bad(s.key, e))?;
                frictions.push((*s.friction, models.len()));
                models.push((Box::new(m), vec![name.clone()]));
            }
        }
        let ham = WallHamaker::new(WallVdwParams {
            hamaker: s.hamaker,
            h0: vdw.h0,
            cutoff_gap: vdw.cutoff_gap,
        })
        .map_err(|e| bad(s.key, e))?;
        if s.hamaker > 0.0 {
            models.push((Box::new(ham), vec![name]));
        }
    }
    let walls: Vec<Wall> = specs.into_iter().map(|s| s.wall).collect();
    let (boxes, names): (Vec<_>, Vec<_>) = models.into_iter().unzip();
    let models = boxes
        .into_iter()
        .zip(&names)
        .map(|(m, n)| (m, n.iter().map(String::as_str).collect()))
        .collect();
    Walls::new(walls, models).map_err(|e| SceneError::input(format!("cannot build the walls: {e}")))
}

/// A VTK XML PolyData piece of a wall's facets (at its current pose).
pub fn wall_vtp(vertices: &[Vec3], triangles: &[[u32; 3]]) -> String {
    let mut s = String::with_capacity(64 * (vertices.len() + triangles.len()) + 512);
    s.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n<PolyData>\n");
    let _ = writeln!(
        s,
        "<Piece NumberOfPoints=\"{}\" NumberOfVerts=\"0\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"{}\">",
        vertices.len(),
        triangles.len()
    );
    s.push_str(
        "<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n",
    );
    for p in vertices {
        let _ = writeln!(s, "{:e} {:e} {:e}", p.x, p.y, p.z);
    }
    s.push_str("</DataArray>\n</Points>\n<Polys>\n<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n");
    for [a, b, c] in triangles {
        let _ = writeln!(s, "{a} {b} {c}");
    }
    s.push_str("</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n");
    for k in 1..=triangles.len() {
        let _ = writeln!(s, "{}", 3 * k);
    }
    s.push_str("</DataArray>\n</Polys>\n</Piece>\n</PolyData>\n</VTKFile>\n");
    s
}

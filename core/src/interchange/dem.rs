//! Digital elevation models in: an ESRI ASCII grid or a GeoTIFF, read by its name's extension
//! (or its first bytes), averaged down to at most [`MAX_DEM_CELLS`] cells, its gaps filled.

use std::sync::Arc;

use super::Raster;
use super::esri_ascii::ReadGrid;
use crate::event::{EventKind, Terrain};
use crate::grid::{Grid, MAX_COLUMNS};
use crate::material::{Lithology, Material, MaterialId};
use crate::scene::Scene;

/// The most cells a terrain keeps: 512 x 512, one or more per column of the largest usual
/// grids. A larger model is averaged down by blocks as it is read.
pub const MAX_DEM_CELLS: usize = 512 * 512;

/// An elevation model as read, with what the reader did to it.
#[derive(Clone, Debug, PartialEq)]
pub struct Dem {
    /// The elevations, every cell with data.
    pub elevations: Raster,
    /// Cells of the file without data, filled from their neighbours.
    pub gaps_filled: usize,
    /// Cells of the file averaged into each cell along each side (1: as read).
    pub block: usize,
    /// False for a GeoTIFF without placement tags (read with 1 m pixels).
    pub georeferenced: bool,
}

impl Dem {
    /// What the reader did, in a sentence for the user (empty when it read the file as it is).
    pub fn report(&self) -> String {
        let mut said = Vec::new();
        if self.block > 1 {
            said.push(format!(
                "averaged down by blocks of {b} x {b} cells to {} x {}",
                self.elevations.ncols,
                self.elevations.nrows,
                b = self.block
            ));
        }
        if self.gaps_filled > 0 {
            said.push(format!(
                "{} cells without data filled from their neighbours",
                self.gaps_filled
            ));
        }
        if !self.georeferenced {
            said.push("no placement tags: read with 1 m pixels".into());
        }
        said.join("; ")
    }
}

/// The formats an elevation model may be in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DemFormat {
    /// ESRI ASCII grid (`.asc`).
    EsriAscii,
    /// GeoTIFF (`.tif`, `.tiff`).
    GeoTiff,
}

impl DemFormat {
    /// The format a file name's extension names, else the one its first bytes show.
    pub fn of(name: &str, bytes: &[u8]) -> Option<DemFormat> {
        let ext = name.rsplit_once('.').map(|(_, e)| e.to_ascii_lowercase());
        match ext.as_deref() {
            Some("asc") => Some(DemFormat::EsriAscii),
            Some("tif" | "tiff") => Some(DemFormat::GeoTiff),
            _ if bytes.starts_with(b"II*\0") || bytes.starts_with(b"MM\0*") => {
                Some(DemFormat::GeoTiff)
            }
            _ if bytes.starts_with(b"II+\0") || bytes.starts_with(b"MM\0+") => {
                Some(DemFormat::GeoTiff)
            }
            _ if bytes
                .iter()
                .take(5)
                .map(u8::to_ascii_lowercase)
                .eq(*b"ncols") =>
            {
                Some(DemFormat::EsriAscii)
            }
            _ => None,
        }
    }
}

/// Reads an elevation model named `name` from its bytes. Every error says what is wrong.
pub fn read_dem(name: &str, bytes: &[u8]) -> Result<Dem, String> {
    let (read, georeferenced): (ReadGrid, bool) = match DemFormat::of(name, bytes) {
        Some(DemFormat::EsriAscii) => {
            let text = std::str::from_utf8(bytes)
                .map_err(|_| format!("{name:?} is not text: an ESRI ASCII grid is"))?;
            let read = super::esri_ascii::read(text, MAX_DEM_CELLS)
                .map_err(|e| format!("{name:?}, {e}"))?;
            (read, true)
        }
        Some(DemFormat::GeoTiff) => {
            super::geotiff::read(bytes, MAX_DEM_CELLS).map_err(|e| format!("{name:?} is {e}"))?
        }
        None => {
            return Err(format!(
                "{name:?} is neither an ESRI ASCII grid (.asc) nor a GeoTIFF (.tif)"
            ));
        }
    };
    let mut elevations = read.grid;
    let filled = elevations
        .fill_gaps()
        .map_err(|e| format!("{name:?}: {e}"))?;
    Ok(Dem {
        elevations,
        gaps_filled: filled.max(read.nodata_cells),
        block: read.block,
        georeferenced,
    })
}

/// The bytes of a file named `name` that holds `elevations`: a GeoTIFF for `.tif`/`.tiff`, an
/// ESRI ASCII grid otherwise.
pub fn dem_bytes(name: &str, elevations: &Raster) -> Result<Vec<u8>, String> {
    match DemFormat::of(name, &[]) {
        Some(DemFormat::GeoTiff) => super::geotiff::write(elevations),
        _ => Ok(elevations.to_text().into_bytes()),
    }
}

/// The datum a terrain takes unless told: below the lowest elevation by half the relief (and
/// 10 m at least), so that the ground is thick enough everywhere to cut rivers into.
pub fn default_datum_m(elevations: &Raster) -> f64 {
    let [lo, hi] = elevations.range().unwrap_or([0.0, 0.0]);
    lo - (0.5 * (hi - lo)).max(10.0)
}

/// The material a terrain is made of: the scene's material of that name, else a new one
/// (crystalline bedrock's grey, or the palette's rock of that name) added to the scene.
fn terrain_material(scene: &mut Scene, name: &str) -> Result<MaterialId, String> {
    if name.trim().is_empty() {
        return Err("the terrain's material needs a name".into());
    }
    if let Some(id) = scene.material_named(name) {
        return Ok(id);
    }
    let material = crate::material::palette()
        .into_iter()
        .find(|m| m.name == name)
        .unwrap_or_else(|| Material::new(name, [0x8e, 0x86, 0x84], Lithology::Crystalline, 1.0));
    scene.materials.push(material);
    Ok(MaterialId(scene.materials.len() as u32 - 1))
}

/// The terrain event of an elevation model named `dem` (a plain file name).
fn terrain(dem: &str, elevations: Raster, datum_m: f64, material: MaterialId) -> EventKind {
    EventKind::Terrain(Terrain {
        dem: dem.to_string(),
        elevations: Arc::new(elevations),
        datum_m,
        material,
    })
}

/// The box for an elevation model: its extent, `columns` columns along its longer side
/// (square cells), from the datum (`None`: [`default_datum_m`]) to above the highest
/// elevation by a third of the height again, room to deposit on the hills.
pub fn terrain_grid(
    elevations: &Raster,
    columns: u32,
    datum_m: Option<f64>,
) -> Result<Grid, String> {
    elevations.check()?;
    if !(2..=MAX_COLUMNS).contains(&columns) {
        return Err(format!(
            "the grid needs 2 to {MAX_COLUMNS} columns along its longer side, not {columns}"
        ));
    }
    let datum = datum_m.unwrap_or_else(|| default_datum_m(elevations));
    let [_, hi] = elevations.range().ok_or("no cell of the grid has data")?;
    if !datum.is_finite() || datum >= hi {
        return Err(format!(
            "the datum ({datum} m) must lie below the highest elevation ({hi} m)"
        ));
    }
    let [lx, ly] = elevations.extent_m();
    let cell = lx.max(ly) / f64::from(columns);
    let cols = |l: f64| ((l / cell).round() as u32).clamp(1, MAX_COLUMNS);
    Ok(Grid {
        columns: [cols(lx), cols(ly)],
        size_m: [lx, ly, box_height_m(hi, datum)],
    })
}

/// The height of a box for ground up to `hi` above a floor at `datum`: a third more, room to
/// deposit on the hills, rounded up to the metre.
fn box_height_m(hi: f64, datum: f64) -> f64 {
    ((hi - datum) * 4.0 / 3.0).ceil()
}

/// A new scene on an elevation model, in the box [`terrain_grid`] gives: the terrain of
/// `material` is its first event; the palette's materials follow.
pub fn terrain_scene(
    dem: &str,
    elevations: Raster,
    columns: u32,
    material: &str,
    datum_m: Option<f64>,
) -> Result<Scene, String> {
    let grid = terrain_grid(&elevations, columns, datum_m)?;
    let scene = Scene::new(grid, crate::material::palette());
    with_terrain(&scene, dem, elevations, material, datum_m)
}

/// `scene` with an elevation model's terrain as its first event (the box's map extent kept;
/// the model's lower-left corner at its south-west corner), the datum `None` for
/// [`default_datum_m`]. A box too low for the ground is raised as [`terrain_grid`] would
/// make it.
pub fn with_terrain(
    scene: &Scene,
    dem: &str,
    elevations: Raster,
    material: &str,
    datum_m: Option<f64>,
) -> Result<Scene, String> {
    crate::backdrop::check_name(dem)?;
    let datum = datum_m.unwrap_or_else(|| default_datum_m(&elevations));
    let mut out = scene.clone();
    if let Some([_, hi]) = elevations.range() {
        let lz = box_height_m(hi, datum);
        if lz.is_finite() && lz > out.grid.size_m[2] {
            out.grid.size_m[2] = lz;
        }
    }
    let m = terrain_material(&mut out, material)?;
    out.insert(0, Some(dem.to_string()), terrain(dem, elevations, datum, m));
    out.validate().map_err(|e| e.to_string())?;
    Ok(out)
}

/// Whether two grids hold the same elevations: the same shape and placement, values within a
/// micrometre (what an ESRI ASCII grid keeps).
pub fn same_elevations(a: &Raster, b: &Raster) -> bool {
    a.ncols == b.ncols
        && a.nrows == b.nrows
        && a.corner == b.corner
        && a.cell == b.cell
        && a.values.len() == b.values.len()
        && a.values
            .iter()
            .zip(&b.values)
            .all(|(x, y)| (x - y).abs() <= 1e-6 * (1.0 + x.abs()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn hill() -> Raster {
        Raster::from_fn([12, 9], [431_000.0, 5_120_000.0], [25.0, 25.0], |i, r| {
            let (i, r) = (i as f64, r as f64);
            812.25 + 40.0 * (-((i - 5.0).powi(2) + (r - 4.0).powi(2)) / 10.0).exp()
        })
    }

    #[test]
    fn both_formats_read_back_what_was_written() {
        for name in ["hill.asc", "hill.tif"] {
            let bytes = dem_bytes(name, &hill()).unwrap();
            let dem = read_dem(name, &bytes).unwrap();
            assert!(same_elevations(&dem.elevations, &hill()), "{name}");
            assert_eq!((dem.gaps_filled, dem.block), (0, 1));
            assert!(dem.georeferenced && dem.report().is_empty());
            // Without an extension the first bytes tell.
            assert!(same_elevations(
                &read_dem("hill", &bytes).unwrap().elevations,
                &hill()
            ));
        }
    }

    #[test]
    fn gaps_are_filled_and_reported() {
        let mut h = hill();
        h.values[13] = f64::NAN;
        h.values[14] = f64::NAN;
        let dem = read_dem("h.asc", h.to_text().as_bytes()).unwrap();
        assert_eq!(dem.gaps_filled, 2);
        assert!(dem.elevations.values.iter().all(|v| v.is_finite()));
        assert!(
            dem.report().contains("2 cells without data"),
            "{}",
            dem.report()
        );
        let empty = Raster {
            values: vec![f64::NAN; 108],
            ..hill()
        };
        let e = read_dem("h.asc", empty.to_text().as_bytes()).unwrap_err();
        assert!(e.contains("no cell"), "{e}");
    }

    #[test]
    fn what_is_not_an_elevation_model_says_so() {
        assert!(
            read_dem("x.png", b"\x89PNG")
                .unwrap_err()
                .contains("neither")
        );
        assert!(
            read_dem("x.asc", b"\xff\xfe")
                .unwrap_err()
                .contains("not text")
        );
        let e = read_dem("x.asc", b"ncols 3\nnrows 2\n").unwrap_err();
        assert!(e.starts_with("\"x.asc\""), "{e}");
    }

    #[test]
    fn a_terrain_scene_spans_the_model_and_stands_on_the_datum() {
        let scene = terrain_scene("hill.asc", hill(), 64, "bedrock", None).unwrap();
        assert_eq!(scene.grid.columns, [64, 48]);
        assert_eq!(&scene.grid.size_m[..2], &[300.0, 225.0]);
        let EventKind::Terrain(t) = &scene.events[0].kind else {
            panic!("the first event is the terrain");
        };
        // Relief 40 m (less a little: the hill's top is not on a cell centre): the datum
        // 20 m below the lowest cell.
        let [lo, hi] = hill().range().unwrap();
        assert_eq!(t.datum_m, lo - 0.5 * (hi - lo));
        assert!(scene.grid.size_m[2] >= hi - t.datum_m);
        assert_eq!(scene.material(t.material).name, "bedrock");
        // An existing material is used, a new name added once.
        let again = with_terrain(&scene, "hill.asc", hill(), "bedrock", Some(700.0)).unwrap();
        assert_eq!(again.materials.len(), scene.materials.len());
        assert_eq!(again.events.len(), 2);
        // The box is raised to hold the ground, its map extent kept.
        assert!(again.grid.size_m[2] >= hi - 700.0);
        assert_eq!(again.grid.columns, scene.grid.columns);
        let sand = with_terrain(&Scene::blank(), "h.asc", hill(), "sandstone", None).unwrap();
        assert_eq!(sand.materials.len(), Scene::blank().materials.len());
        // Bad requests say what is wrong.
        assert!(terrain_scene("hill.asc", hill(), 1, "bedrock", None).is_err());
        assert!(terrain_scene("hill.asc", hill(), 64, "bedrock", Some(900.0)).is_err());
        assert!(terrain_scene("../hill.asc", hill(), 64, "bedrock", None).is_err());
        assert!(terrain_scene("hill.asc", hill(), 64, " ", None).is_err());
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

        /// Damaged or random bytes give an error or a grid, never a panic.
        #[test]
        fn garbage_never_panics(
            asc in any::<bool>(),
            flips in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 0..12),
            cut in any::<prop::sample::Index>(),
        ) {
            let name = if asc { "g.asc" } else { "g.tif" };
            let mut bytes = dem_bytes(name, &hill()).unwrap();
            for (at, b) in flips {
                let k = at.index(bytes.len());
                bytes[k] = b;
            }
            let keep = cut.index(bytes.len() + 1);
            if let Ok(dem) = read_dem(name, &bytes[..keep]) {
                prop_assert!(dem.elevations.check().is_ok());
                prop_assert!(dem.elevations.values.iter().all(|v| v.is_finite()));
            }
        }
    }
}

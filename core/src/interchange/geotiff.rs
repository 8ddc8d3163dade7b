//! GeoTIFF elevation models: one band of integer or floating-point samples, placed by the
//! GeoTIFF tags (`ModelPixelScale` with `ModelTiepoint`, or a `ModelTransformation` without
//! rotation), with GDAL's nodata tag.
//!
//! The image is read one strip or tile at a time and averaged down by blocks as it arrives,
//! as an ESRI ASCII grid is: a file of any size costs at most `max_cells` values and one
//! chunk of memory.

use std::io::Cursor;

use tiff::decoder::{ChunkType, Decoder, DecodingResult, Limits};
use tiff::tags::Tag;
use tiff::{ColorType, TiffError};

use tiff::encoder::{Compression, DeflateLevel, TiffEncoder, colortype};

use super::Raster;
use super::esri_ascii::{NODATA, ReadGrid};
use super::raster::Downsampler;

/// The largest strip or tile the reader decodes at once.
const MAX_CHUNK_BYTES: usize = 64 << 20;

/// Where a GeoTIFF's pixels lie: its lower-left corner and cell size, and whether the file
/// said so.
struct Placement {
    corner: [f64; 2],
    cell: [f64; 2],
}

/// Reads a single-band GeoTIFF. More than `max_cells` pixels are averaged down by square
/// blocks; [`ReadGrid::block`] tells by how much. A file without placement tags is read with
/// 1 m pixels, its lower-left corner at the origin; the error names what is wrong otherwise.
pub fn read(bytes: &[u8], max_cells: usize) -> Result<(ReadGrid, bool), String> {
    let mut limits = Limits::default();
    limits.decoding_buffer_size = MAX_CHUNK_BYTES;
    let mut d = Decoder::new(Cursor::new(bytes))
        .map_err(|e| describe(&e))?
        .with_limits(limits);
    let (width, height) = d.dimensions().map_err(|e| describe(&e))?;
    match d.colortype().map_err(|e| describe(&e))? {
        ColorType::Gray(_) => {}
        ColorType::Multiband { num_samples, .. } => {
            return Err(format!(
                "the image has {num_samples} bands; an elevation model has one"
            ));
        }
        other => {
            return Err(format!(
                "the image is in colour ({other:?}); an elevation model has one band of elevations"
            ));
        }
    }
    let (w, h) = (width as usize, height as usize);
    let placed = placement(&mut d, height)?;
    let georeferenced = placed.is_some();
    let placed = placed.unwrap_or(Placement {
        corner: [0.0, 0.0],
        cell: [1.0, 1.0],
    });
    let nodata = match d.find_tag(Tag::GdalNodata) {
        Ok(Some(v)) => {
            let text = v.into_string().map_err(|e| describe(&e))?;
            let text = text.trim_matches(|c: char| c == '\0' || c.is_whitespace());
            Some(
                text.parse::<f64>()
                    .map_err(|_| format!("the nodata tag {text:?} is not a number"))?,
            )
        }
        Ok(None) => None,
        Err(e) => return Err(describe(&e)),
    };
    let mut out = Downsampler::new(w, h, max_cells);
    let (cw, ch) = d.chunk_dimensions();
    let (cw, ch) = (cw.max(1) as usize, ch.max(1) as usize);
    let (chunks, across) = match d.get_chunk_type() {
        ChunkType::Strip => (d.strip_count().map_err(|e| describe(&e))?, 1),
        ChunkType::Tile => (d.tile_count().map_err(|e| describe(&e))?, w.div_ceil(cw)),
    };
    for k in 0..chunks {
        let (x0, y0) = ((k as usize % across) * cw, (k as usize / across) * ch);
        let (dw, dh) = d.chunk_data_dimensions(k);
        let data = d.read_chunk(k).map_err(|e| describe(&e))?;
        let value = samples(&data);
        let (dw, dh) = (dw as usize, dh as usize);
        for r in 0..dh {
            for i in 0..dw {
                let (x, y) = (x0 + i, y0 + r);
                if x >= w || y >= h {
                    continue;
                }
                let v = value(r * dw + i);
                let v = match v {
                    Some(v) if nodata != Some(v) && v.is_finite() => Some(v),
                    _ => None,
                };
                out.add(x, y, v);
            }
        }
    }
    Ok((
        ReadGrid {
            nodata_cells: out.nodata_cells,
            block: out.block,
            grid: out.finish(placed.corner, placed.cell),
        },
        georeferenced,
    ))
}

/// The sample at an index of a decoded chunk as `f64` (`None` beyond its end).
fn samples(data: &DecodingResult) -> Box<dyn Fn(usize) -> Option<f64> + '_> {
    match data {
        DecodingResult::U8(v) => Box::new(|k| v.get(k).map(|&x| f64::from(x))),
        DecodingResult::U16(v) => Box::new(|k| v.get(k).map(|&x| f64::from(x))),
        DecodingResult::U32(v) => Box::new(|k| v.get(k).map(|&x| f64::from(x))),
        DecodingResult::U64(v) => Box::new(|k| v.get(k).map(|&x| x as f64)),
        DecodingResult::I8(v) => Box::new(|k| v.get(k).map(|&x| f64::from(x))),
        DecodingResult::I16(v) => Box::new(|k| v.get(k).map(|&x| f64::from(x))),
        DecodingResult::I32(v) => Box::new(|k| v.get(k).map(|&x| f64::from(x))),
        DecodingResult::I64(v) => Box::new(|k| v.get(k).map(|&x| x as f64)),
        DecodingResult::F16(v) => Box::new(|k| v.get(k).map(|&x| f64::from(x.to_f32()))),
        DecodingResult::F32(v) => Box::new(|k| v.get(k).map(|&x| f64::from(x))),
        DecodingResult::F64(v) => Box::new(|k| v.get(k).copied()),
    }
}

/// The placement the GeoTIFF tags give, `None` when the file has none.
fn placement(d: &mut Decoder<Cursor<&[u8]>>, height: u32) -> Result<Option<Placement>, String> {
    let get = |d: &mut Decoder<Cursor<&[u8]>>, tag: Tag| -> Result<Option<Vec<f64>>, String> {
        match d.find_tag(tag) {
            Ok(Some(v)) => v.into_f64_vec().map(Some).map_err(|e| describe(&e)),
            Ok(None) => Ok(None),
            Err(e) => Err(describe(&e)),
        }
    };
    let scale = get(d, Tag::ModelPixelScaleTag)?;
    let tie = get(d, Tag::ModelTiepointTag)?;
    let transform = get(d, Tag::ModelTransformationTag)?;
    // The world position of the image's upper-left corner and the pixel size.
    let (upper_left, cell) = match (scale, tie, transform) {
        (Some(s), Some(t), _) if s.len() >= 2 && t.len() >= 6 => {
            ([t[3] - t[0] * s[0], t[4] + t[1] * s[1]], [s[0], s[1]])
        }
        (_, _, Some(m)) if m.len() >= 16 => {
            if m[1] != 0.0 || m[4] != 0.0 {
                return Err("the image is rotated on the map; geosketch reads north-up elevation models (warp it first, with gdalwarp)".into());
            }
            ([m[3], m[7]], [m[0], -m[5]])
        }
        (None, None, None) => return Ok(None),
        _ => return Err("the GeoTIFF's placement tags are incomplete".into()),
    };
    if !cell.iter().all(|c| c.is_finite() && *c > 0.0) || !upper_left.iter().all(|c| c.is_finite())
    {
        return Err(format!(
            "the GeoTIFF's pixel size {cell:?} must be positive (north up)"
        ));
    }
    // With `RasterPixelIsPoint` the tie point is the first pixel's centre, not its corner.
    let half = if pixel_is_point(d)? { 0.5 } else { 0.0 };
    let upper_left = [
        upper_left[0] - half * cell[0],
        upper_left[1] + half * cell[1],
    ];
    Ok(Some(Placement {
        corner: [upper_left[0], upper_left[1] - f64::from(height) * cell[1]],
        cell,
    }))
}

/// A GeoTIFF of `elevations`: one band of 64-bit floats, deflated, placed by
/// `ModelPixelScale` and `ModelTiepoint` (the upper-left corner of the first pixel), the
/// cells without data as GDAL's nodata value.
pub fn write(elevations: &Raster) -> Result<Vec<u8>, String> {
    let fail = |e: TiffError| format!("the GeoTIFF cannot be written: {e}");
    let (w, h) = (
        u32::try_from(elevations.ncols).map_err(|_| "the grid is too wide for a TIFF")?,
        u32::try_from(elevations.nrows).map_err(|_| "the grid is too tall for a TIFF")?,
    );
    let mut bytes = Vec::new();
    let mut enc = TiffEncoder::new(Cursor::new(&mut bytes))
        .map_err(fail)?
        .with_compression(Compression::Deflate(DeflateLevel::Balanced));
    let mut image = enc
        .new_image::<colortype::Gray64Float>(w, h)
        .map_err(fail)?;
    let [cx, cy] = elevations.cell;
    let top = elevations.corner[1] + f64::from(h) * cy;
    let dir = image.encoder();
    dir.write_tag(Tag::ModelPixelScaleTag, &[cx, cy, 0.0][..])
        .map_err(fail)?;
    dir.write_tag(
        Tag::ModelTiepointTag,
        &[0.0, 0.0, 0.0, elevations.corner[0], top, 0.0][..],
    )
    .map_err(fail)?;
    dir.write_tag(Tag::GdalNodata, &*NODATA.to_string())
        .map_err(fail)?;
    let data: Vec<f64> = elevations
        .values
        .iter()
        .map(|v| if v.is_finite() { *v } else { NODATA })
        .collect();
    image.write_data(&data).map_err(fail)?;
    Ok(bytes)
}

/// Whether the GeoKey directory says `GTRasterTypeGeoKey` (1025) is `RasterPixelIsPoint` (2).
/// Its entries follow a four-number header, each `[key, location, count, value]`, the value in
/// place where the location is 0.
fn pixel_is_point(d: &mut Decoder<Cursor<&[u8]>>) -> Result<bool, String> {
    let keys = match d.find_tag(Tag::GeoKeyDirectoryTag) {
        Ok(Some(v)) => v.into_u16_vec().map_err(|e| describe(&e))?,
        Ok(None) => return Ok(false),
        Err(e) => return Err(describe(&e)),
    };
    Ok(keys
        .get(4..)
        .unwrap_or_default()
        .chunks_exact(4)
        .any(|k| k[0] == 1025 && k[1] == 0 && k[3] == 2))
}

fn describe(e: &TiffError) -> String {
    format!("not a readable TIFF: {e}")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small GeoTIFF of `w` x `h` float pixels, `value(x, y)` (rows from the north).
    pub(crate) fn geotiff(w: u32, h: u32, value: impl Fn(u32, u32) -> f32) -> Vec<u8> {
        geotiff_with(w, h, value, None)
    }

    /// Like [`geotiff`], with a GeoKey directory.
    fn geotiff_with(
        w: u32,
        h: u32,
        value: impl Fn(u32, u32) -> f32,
        keys: Option<&[u16]>,
    ) -> Vec<u8> {
        let mut bytes = Vec::new();
        let mut enc = TiffEncoder::new(Cursor::new(&mut bytes)).unwrap();
        let mut image = enc.new_image::<colortype::Gray32Float>(w, h).unwrap();
        image.rows_per_strip(3).unwrap();
        image
            .encoder()
            .write_tag(Tag::ModelPixelScaleTag, &[30.0f64, 30.0, 0.0][..])
            .unwrap();
        image
            .encoder()
            .write_tag(
                Tag::ModelTiepointTag,
                &[0.0f64, 0.0, 0.0, 500_000.0, 4_200_000.0, 0.0][..],
            )
            .unwrap();
        image.encoder().write_tag(Tag::GdalNodata, "-9999").unwrap();
        if let Some(keys) = keys {
            image
                .encoder()
                .write_tag(Tag::GeoKeyDirectoryTag, keys)
                .unwrap();
        }
        let data: Vec<f32> = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| value(x, y))
            .collect();
        image.write_data(&data).unwrap();
        bytes
    }

    #[test]
    fn reads_the_placement_the_nodata_and_the_values() {
        let bytes = geotiff(7, 5, |x, y| {
            if (x, y) == (2, 1) {
                -9999.0
            } else {
                (x * 10 + y) as f32
            }
        });
        let (read, georeferenced) = read(&bytes, 1000).unwrap();
        assert!(georeferenced);
        let g = &read.grid;
        assert_eq!(
            (g.ncols, g.nrows, read.block, read.nodata_cells),
            (7, 5, 1, 1)
        );
        assert_eq!(g.cell, [30.0, 30.0]);
        assert_eq!(g.corner, [500_000.0, 4_200_000.0 - 5.0 * 30.0]);
        assert_eq!(g.at(3, 4), 34.0);
        assert!(g.at(2, 1).is_nan());
    }

    /// A tie point on the first pixel's centre (`RasterPixelIsPoint`) puts the corner half a
    /// pixel further out; `RasterPixelIsArea` (1) leaves it.
    #[test]
    fn a_point_raster_is_placed_by_its_pixel_centres() {
        for (raster_type, shift) in [(1u16, 0.0), (2, 15.0)] {
            let keys = [1, 1, 0, 2, 1024, 0, 1, 1, 1025, 0, 1, raster_type];
            let bytes = geotiff_with(4, 3, |x, _| x as f32, Some(&keys));
            let (read, _) = read(&bytes, 100).unwrap();
            assert_eq!(
                read.grid.corner,
                [500_000.0 - shift, 4_200_000.0 - 90.0 + shift],
                "raster type {raster_type}"
            );
        }
    }

    #[test]
    fn a_large_image_is_averaged_down_by_blocks() {
        let bytes = geotiff(40, 30, |x, _| x as f32);
        let (read, _) = read(&bytes, 300).unwrap();
        assert_eq!(read.block, 2);
        assert_eq!((read.grid.ncols, read.grid.nrows), (20, 15));
        assert_eq!(read.grid.cell, [60.0, 60.0]);
        assert_eq!(read.grid.at(0, 0), 0.5);
    }

    #[test]
    fn damaged_files_are_errors() {
        let bytes = geotiff(8, 8, |x, y| (x + y) as f32);
        for cut in [0, 4, 8, 60, bytes.len() / 2, bytes.len() - 1] {
            assert!(read(&bytes[..cut], 1000).is_err(), "cut at {cut}");
        }
        assert!(read(b"II*\0garbage", 1000).is_err());
    }
}

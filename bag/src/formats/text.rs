//! Readers for the files a user hands to guider: ROS map_server maps, odometry and TCP CSV files,
//! and object lists. Every error names the file, the line when there is one, and what was expected.

use std::fmt;
use std::path::{Path, PathBuf};

use guider_core::{GridGeometry, ObjectSpec, OccupancyGrid, OdomSample, TcpSample};
use serde::Deserialize;

/// A bad input file.
#[derive(Debug, Clone, PartialEq)]
pub struct InputError {
    /// The file.
    pub file: PathBuf,
    /// 1-based line, when known.
    pub line: Option<u64>,
    /// What was expected.
    pub msg: String,
}

impl InputError {
    fn new(file: &Path, line: Option<u64>, msg: impl Into<String>) -> Self {
        Self {
            file: file.to_path_buf(),
            line,
            msg: msg.into(),
        }
    }
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(l) => write!(f, "{}:{}: {}", self.file.display(), l, self.msg),
            None => write!(f, "{}: {}", self.file.display(), self.msg),
        }
    }
}

impl std::error::Error for InputError {}

/// Largest |t| accepted in a time column (s): about 31 years, well inside 64-bit nanoseconds.
pub const MAX_SECONDS: f64 = 1e9;

/// The longest gap accepted between two consecutive rows of one stream (s). A robot's
/// odometry or TCP stream never pauses for an hour within one run; such a gap is two recordings
/// in one file (or a wrong time column), and running through it would cost 9·10⁵ ticks per hour
/// with no input. Split the file at the gap.
pub const MAX_GAP_S: f64 = 3600.0;

/// Largest |value| accepted in a position or velocity column (m, m/s): 1000 km. A larger value
/// is a unit or parsing error, and squared distances of 1e300 overflow to infinity.
pub const MAX_MAGNITUDE: f64 = 1e6;

/// Seconds (as written in a file) to integer nanoseconds.
pub fn seconds_to_ns(t: f64) -> i64 {
    (t * 1e9).round() as i64
}

/// The largest map accepted, in cells: 10⁸ (10 km × 10 km at 1 m, 500 m × 500 m at 5 cm),
/// several hundred MB of layers. A larger image is refused before it is decoded.
pub const MAX_MAP_CELLS: u64 = 100_000_000;

/// The map resolutions accepted (m per cell): from 0.1 mm to 100 m.
pub const MAP_RESOLUTION_RANGE: (f64, f64) = (1e-4, 100.0);

/// map_server's keys, and only those: a misspelt optional key (`negat: 1`) would otherwise be
/// ignored and its default used.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MapYaml {
    image: String,
    resolution: f64,
    origin: Vec<f64>,
    #[serde(default)]
    negate: i64,
    occupied_thresh: f64,
    free_thresh: f64,
    #[serde(default)]
    mode: Option<String>,
}

/// Loads a ROS map_server map (YAML + PGM/PNG image) as a ternary occupancy grid, row 0 = lowest
/// y. Trinary interpretation as map_server does it: `p = (255 − v)/255` (or `v/255` when
/// `negate: 1`); occupied when `p > occupied_thresh`, free when `p < free_thresh`, else unknown.
pub fn load_map(yaml: &Path) -> Result<OccupancyGrid, InputError> {
    let text = std::fs::read_to_string(yaml)
        .map_err(|e| InputError::new(yaml, None, format!("cannot read map YAML: {e}")))?;
    let m: MapYaml = serde_norway::from_str(&text).map_err(|e| {
        InputError::new(
            yaml,
            e.location().map(|l| l.line() as u64),
            format!("expected a map_server map (image, resolution, origin, negate, occupied_thresh, free_thresh): {e}"),
        )
    })?;
    let key_line = |key: &str| {
        text.lines()
            .position(|l| l.trim_start().starts_with(&format!("{key}:")))
            .map(|i| i as u64 + 1)
    };
    let (rmin, rmax) = MAP_RESOLUTION_RANGE;
    if !(m.resolution.is_finite() && m.resolution >= rmin && m.resolution <= rmax) {
        return Err(InputError::new(
            yaml,
            key_line("resolution"),
            format!(
                "resolution must be a number of metres per cell in [{rmin}, {rmax}], got {}",
                m.resolution
            ),
        ));
    }
    if m.origin.len() != 3
        || !m
            .origin
            .iter()
            .all(|v| v.is_finite() && v.abs() <= MAX_MAGNITUDE)
    {
        return Err(InputError::new(
            yaml,
            key_line("origin"),
            format!("origin must be [x, y, yaw] with finite values of at most {MAX_MAGNITUDE:e} m"),
        ));
    }
    if m.origin[2].abs() > 1e-9 {
        return Err(InputError::new(
            yaml,
            key_line("origin"),
            "a rotated map (origin yaw != 0) is not supported; rotate the image instead",
        ));
    }
    if !(m.free_thresh >= 0.0 && m.occupied_thresh <= 1.0 && m.free_thresh <= m.occupied_thresh) {
        return Err(InputError::new(
            yaml,
            key_line("free_thresh"),
            "expected 0 <= free_thresh <= occupied_thresh <= 1",
        ));
    }
    if !(m.negate == 0 || m.negate == 1) {
        return Err(InputError::new(
            yaml,
            key_line("negate"),
            "negate must be 0 or 1",
        ));
    }
    if let Some(mode) = &m.mode {
        if mode != "trinary" {
            return Err(InputError::new(
                yaml,
                key_line("mode"),
                format!("only mode: trinary is supported, got `{mode}`"),
            ));
        }
    }
    let img_path = yaml.parent().unwrap_or(Path::new("")).join(&m.image);
    if !img_path.is_file() {
        let what = if img_path.is_dir() {
            "is a directory"
        } else {
            "does not exist"
        };
        return Err(InputError::new(
            yaml,
            key_line("image"),
            format!(
                "map image {} {what}; expected a PGM or PNG file",
                img_path.display()
            ),
        ));
    }
    let bad_image = |e: &dyn std::fmt::Display| {
        InputError::new(
            &img_path,
            None,
            format!("expected a PGM or PNG map image: {e}"),
        )
    };
    let (dw, dh) = image::ImageReader::open(&img_path)
        .and_then(|r| r.with_guessed_format())
        .map_err(|e| bad_image(&e))?
        .into_dimensions()
        .map_err(|e| bad_image(&e))?;
    if dw as u64 * dh as u64 > MAX_MAP_CELLS {
        return Err(InputError::new(
            &img_path,
            None,
            format!(
                "map image {dw} × {dh} is {} cells; at most {MAX_MAP_CELLS} are accepted (crop the map or use a coarser resolution)",
                dw as u64 * dh as u64
            ),
        ));
    }
    let palette = std::fs::File::open(&img_path)
        .and_then(|f| crate::png_palette::palette_problem(std::io::BufReader::new(f)))
        .map_err(|e| bad_image(&e))?;
    if let Some(problem) = palette {
        return Err(bad_image(&problem));
    }
    let img = image::open(&img_path)
        .map_err(|e| {
            InputError::new(
                &img_path,
                None,
                format!("expected a PGM or PNG map image: {e}"),
            )
        })?
        .to_luma8();
    let (w, h) = (img.width() as usize, img.height() as usize);
    if w == 0 || h == 0 {
        return Err(InputError::new(&img_path, None, "map image is empty"));
    }
    let mut occ = vec![0i8; w * h];
    for (x, y, p) in img.enumerate_pixels() {
        let v = p.0[0] as f64;
        let prob = if m.negate == 1 {
            v / 255.0
        } else {
            (255.0 - v) / 255.0
        };
        let o = if prob > m.occupied_thresh {
            1
        } else if prob < m.free_thresh {
            0
        } else {
            -1
        };
        // Image row 0 is the top (highest y); grid row 0 is the lowest y.
        let row = h - 1 - y as usize;
        occ[row * w + x as usize] = o;
    }
    Ok(OccupancyGrid {
        geometry: GridGeometry {
            width: w,
            height: h,
            resolution: m.resolution,
            origin: [m.origin[0], m.origin[1]],
        },
        occ,
    })
}

/// Reads a CSV whose header must contain `columns` (any order, extra columns ignored) into rows
/// of finite numbers, checking that column `columns[0]` (time) never decreases.
fn read_numeric_csv(path: &Path, columns: &[&str]) -> Result<Vec<(u64, Vec<f64>)>, InputError> {
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
        .map_err(|e| InputError::new(path, None, format!("cannot read CSV: {e}")))?;
    let header = rdr
        .headers()
        .map_err(|e| InputError::new(path, Some(1), format!("bad CSV header: {e}")))?
        .clone();
    let expected = columns.join(",");
    if header.is_empty() {
        return Err(InputError::new(
            path,
            None,
            format!("empty file; expected the header `{expected}` and at least one row"),
        ));
    }
    let mut idx = Vec::new();
    for c in columns {
        let at: Vec<usize> = (0..header.len()).filter(|&i| &header[i] == *c).collect();
        if at.len() > 1 {
            return Err(InputError::new(
                path,
                Some(1),
                format!(
                    "column `{c}` appears {} times in the header (columns {}); expected it once",
                    at.len(),
                    at.iter()
                        .map(|i| (i + 1).to_string())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ));
        }
        match header.iter().position(|h| h == *c) {
            Some(i) => idx.push(i),
            None => {
                return Err(InputError::new(
                    path,
                    Some(1),
                    format!("missing column `{c}`; expected the header `{expected}`"),
                ))
            }
        }
    }
    let mut rows = Vec::new();
    let mut last_t = f64::NEG_INFINITY;
    for rec in rdr.records() {
        let rec = rec.map_err(|e| {
            let line = e.position().map(|p| p.line());
            InputError::new(path, line, format!("bad CSV row: {e}"))
        })?;
        let line = rec.position().map_or(0, |p| p.line());
        let mut vals = Vec::with_capacity(columns.len());
        for (c, &i) in columns.iter().zip(&idx) {
            let s = rec.get(i).unwrap_or("");
            let v: f64 = s.parse().map_err(|_| {
                InputError::new(
                    path,
                    Some(line),
                    format!("column `{c}`: expected a number, found `{s}`"),
                )
            })?;
            if !v.is_finite() {
                return Err(InputError::new(
                    path,
                    Some(line),
                    format!("column `{c}`: expected a finite number, found `{s}`"),
                ));
            }
            if !vals.is_empty() && v.abs() > MAX_MAGNITUDE {
                return Err(InputError::new(
                    path,
                    Some(line),
                    format!("column `{c}`: {s} is out of range; expected |{c}| ≤ {MAX_MAGNITUDE:e} (m, m/s)"),
                ));
            }
            vals.push(v);
        }
        if vals[0].abs() >= MAX_SECONDS {
            return Err(InputError::new(
                path,
                Some(line),
                format!(
                    "column `{}`: time {} s is out of range; expected |t| < {MAX_SECONDS} s",
                    columns[0], vals[0]
                ),
            ));
        }
        if vals[0] < last_t {
            return Err(InputError::new(
                path,
                Some(line),
                format!(
                    "time goes backwards ({} after {last_t}); rows must be in time order",
                    vals[0]
                ),
            ));
        }
        if !rows.is_empty() && vals[0] - last_t > MAX_GAP_S {
            return Err(InputError::new(
                path,
                Some(line),
                format!(
                    "time gap of {} s after t = {last_t} s; expected gaps under {MAX_GAP_S} s within one stream (split the file at the gap)",
                    vals[0] - last_t
                ),
            ));
        }
        if let Some((prev_line, prev)) = rows.last() {
            let prev: &Vec<f64> = prev;
            if prev[0] == vals[0] && prev[1..] != vals[1..] {
                return Err(InputError::new(
                    path,
                    Some(line),
                    format!(
                        "two rows at t = {} s (lines {prev_line} and {line}) with different values; expected one sample per time",
                        vals[0]
                    ),
                ));
            }
        }
        last_t = vals[0];
        rows.push((line, vals));
    }
    if rows.is_empty() {
        return Err(InputError::new(
            path,
            None,
            format!("no data rows; expected the header `{expected}` and at least one row"),
        ));
    }
    Ok(rows)
}

/// Reads `ODOM.csv` (`t,x,y,vx,vy`: s, m, m, m/s, m/s in the map frame).
pub fn load_odom(path: &Path) -> Result<Vec<OdomSample>, InputError> {
    Ok(read_numeric_csv(path, &["t", "x", "y", "vx", "vy"])?
        .into_iter()
        .map(|(_, v)| OdomSample {
            t_ns: seconds_to_ns(v[0]),
            x: v[1],
            y: v[2],
            vx: v[3],
            vy: v[4],
            yaw: None,
        })
        .collect())
}

/// Reads `TCP.csv` (`t,x,y,z`: s, m).
pub fn load_tcp(path: &Path) -> Result<Vec<TcpSample>, InputError> {
    Ok(read_numeric_csv(path, &["t", "x", "y", "z"])?
        .into_iter()
        .map(|(_, v)| TcpSample {
            t_ns: seconds_to_ns(v[0]),
            p: [v[1], v[2], v[3]],
        })
        .collect())
}

/// One object: `id`, `centroid`, `p0`, and the other keys `guider perceive` writes into its
/// objects.json (read and ignored, so that its output feeds `guider eef`); any other key is a
/// misspelling and refused.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(dead_code)] // perceive's extra keys are read only to be accepted
struct ObjectIn {
    id: String,
    #[serde(deserialize_with = "three_numbers")]
    centroid: [f64; 3],
    #[serde(deserialize_with = "unit_probability")]
    p0: f64,
    #[serde(default)]
    pixels: serde::de::IgnoredAny,
    #[serde(default)]
    bbox: serde::de::IgnoredAny,
    #[serde(default)]
    feasible: serde::de::IgnoredAny,
    #[serde(default)]
    not_judged: serde::de::IgnoredAny,
}

/// A centroid: three numbers, said in words when there are not three (serde's own message for
/// a four-number array is "trailing characters").
fn three_numbers<'de, D: serde::Deserializer<'de>>(d: D) -> Result<[f64; 3], D::Error> {
    let v = Vec::<f64>::deserialize(d)?;
    <[f64; 3]>::try_from(v.as_slice()).map_err(|_| {
        serde::de::Error::custom(format!(
            "centroid has {} numbers; expected length 3, [x, y, z] (m)",
            v.len()
        ))
    })
}

fn unit_probability<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    let v = f64::deserialize(d)?;
    if (0.0..=1.0).contains(&v) {
        Ok(v)
    } else {
        Err(serde::de::Error::custom(format!(
            "p0 = {v} is outside [0, 1]"
        )))
    }
}

/// Reads `OBJECTS.json`: `[{"id": "...", "centroid": [x, y, z], "p0": 0.62}, ...]`, as `guider
/// demo` writes it or as `guider perceive` does (whose further keys are ignored).
pub fn load_objects(path: &Path) -> Result<Vec<ObjectSpec>, InputError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| InputError::new(path, None, format!("cannot read objects JSON: {e}")))?;
    parse_objects(&text, path)
}

/// [`load_objects`] on JSON text held in memory; `path` names it in messages.
pub fn parse_objects(text: &str, path: &Path) -> Result<Vec<ObjectSpec>, InputError> {
    let objs: Vec<ObjectIn> = serde_json::from_str(text).map_err(|e| {
        InputError::new(path, Some(e.line() as u64), format!("expected [{{\"id\": string, \"centroid\": [x, y, z], \"p0\": number in [0, 1]}}, ...]: {e}"))
    })?;
    if objs.is_empty() {
        return Err(InputError::new(
            path,
            None,
            "no objects; expected at least one",
        ));
    }
    let mut out: Vec<ObjectSpec> = Vec::with_capacity(objs.len());
    for (i, o) in objs.into_iter().enumerate() {
        if o.id.trim().is_empty() {
            return Err(InputError::new(
                path,
                None,
                format!("object [{i}]: empty id; expected a name (it heads an output column)"),
            ));
        }
        if !o
            .centroid
            .iter()
            .all(|c| c.is_finite() && c.abs() <= MAX_MAGNITUDE)
        {
            return Err(InputError::new(
                path,
                None,
                format!(
                    "object [{i}] `{}`: centroid {:?}; expected finite coordinates of at most {MAX_MAGNITUDE:e} m",
                    o.id, o.centroid
                ),
            ));
        }
        if out.iter().any(|p| p.id == o.id) {
            return Err(InputError::new(
                path,
                None,
                format!("object [{i}]: id `{}` is used twice", o.id),
            ));
        }
        out.push(ObjectSpec {
            id: o.id,
            centroid: o.centroid,
            p0: o.p0,
        });
    }
    // The manipulation layer normalises the priors; all zero leaves nothing to normalise.
    if out.iter().all(|o| o.p0 == 0.0) {
        return Err(InputError::new(
            path,
            None,
            "every object's p0 is 0; expected at least one positive prior (they are normalised to sum to 1)",
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pgm_map_trinary_rows_flipped_and_negate() {
        let d = tempfile::tempdir().unwrap();
        // 3 × 2 image, top row first: [0, 254, 205] over [254, 254, 0].
        let img = image::GrayImage::from_raw(3, 2, vec![0, 254, 205, 254, 254, 0]).unwrap();
        let pgm = d.path().join("m.pgm");
        img.save_with_format(&pgm, image::ImageFormat::Pnm).unwrap();
        let yaml = d.path().join("m.yaml");
        std::fs::write(&yaml, "image: m.pgm\nresolution: 0.1\norigin: [-1.0, 2.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n").unwrap();
        let g = load_map(&yaml).unwrap();
        assert_eq!((g.geometry.width, g.geometry.height), (3, 2));
        assert_eq!(g.geometry.origin, [-1.0, 2.0]);
        // Grid row 0 is the image's bottom row; 205 gives p = 50/255 = 0.19608 ≥ 0.196: unknown.
        assert_eq!(g.occ, vec![0, 0, 1, 1, 0, -1]);
        std::fs::write(&yaml, "image: m.pgm\nresolution: 0.1\norigin: [-1.0, 2.0, 0.0]\nnegate: 1\noccupied_thresh: 0.65\nfree_thresh: 0.196\n").unwrap();
        let g = load_map(&yaml).unwrap();
        // negate: p = v/255, so 254 is occupied and 0 free; 205 gives 0.804 > 0.65: occupied.
        assert_eq!(g.occ, vec![1, 1, 0, 0, 1, 1]);
    }

    #[test]
    fn a_png_map_whose_palette_would_panic_the_decoder_is_refused() {
        let d = tempfile::tempdir().unwrap();
        let yaml = d.path().join("m.yaml");
        std::fs::write(&yaml, "image: m.png\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n").unwrap();
        let png = d.path().join("m.png");
        std::fs::write(&png, crate::png_palette::tests::indexed_png(&[0; 6])).unwrap();
        assert_eq!(load_map(&yaml).unwrap().occ.len(), 2);
        std::fs::write(&png, crate::png_palette::tests::indexed_png(&[0; 5])).unwrap();
        let e = load_map(&yaml).unwrap_err();
        assert!(e.msg.contains("PLTE chunk is 5 bytes"), "{}", e.msg);
    }

    #[test]
    fn rotated_maps_and_bad_modes_are_refused_with_their_line() {
        let d = tempfile::tempdir().unwrap();
        let yaml = d.path().join("m.yaml");
        std::fs::write(&yaml, "image: m.pgm\nresolution: 0.1\norigin: [0, 0, 0.5]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n").unwrap();
        let e = load_map(&yaml).unwrap_err();
        assert_eq!(e.line, Some(3));
        assert!(e.msg.contains("yaw"), "{}", e.msg);
        std::fs::write(&yaml, "image: m.pgm\nmode: scale\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n").unwrap();
        let e = load_map(&yaml).unwrap_err();
        assert_eq!(e.line, Some(2));
        std::fs::write(&yaml, "image: m.pgm\nresolution: 0.1\n").unwrap();
        let e = load_map(&yaml).unwrap_err();
        assert!(e.msg.contains("origin"), "{}", e.msg);
    }

    #[test]
    fn csv_columns_in_any_order_and_seconds_to_ns() {
        let d = tempfile::tempdir().unwrap();
        let f = d.path().join("o.csv");
        std::fs::write(&f, "vy,vx,y,x,t,extra\n4,3,2,1,0.004,z\n").unwrap();
        let o = load_odom(&f).unwrap();
        assert_eq!(
            o[0],
            OdomSample {
                t_ns: 4_000_000,
                x: 1.0,
                y: 2.0,
                vx: 3.0,
                vy: 4.0,
                yaw: None
            }
        );
        assert_eq!(seconds_to_ns(0.1), 100_000_000);
    }
}

//! PNG figures of a run: the navigation belief over the map and the object probabilities over
//! time, drawn like the paper's belief-map figure (peak marked by a yellow "X") and its
//! probability-evolution figure (one line per object, cue times as dashed lines).
//!
//! Drawing uses `plotters` with its bitmap backend and an embedded DejaVu Sans font
//! (`assets/DejaVuSans.ttf`, licence in `assets/DejaVu-LICENSE`), so no system font is needed;
//! the finished RGB buffer is encoded with the `image` crate.
//!
//! * [`belief_png`]: heat map in map-frame metres, y up (grid row 0 at the bottom), inferno colour
//!   map on a fixed `0..1` scale with a colour bar. Grids larger than [`MAX_CELLS_PER_SIDE`]
//!   cells per side are max-pooled by an integer factor `k` (each pixel shows the maximum of a
//!   `k × k` block), so a single hot cell stays visible; small grids are enlarged to about
//!   [`TARGET_MAP_PX`] pixels per side.
//! * [`probs_png`]: probability (`0..1`) against time (s); series longer than a few points per
//!   pixel are decimated to the first, minimum, maximum and last point of each pixel column,
//!   which keeps spikes.
//!
//! Neither function panics on empty input (it draws the axes alone); NaN values are skipped
//! (a NaN belief cell is drawn grey, a NaN probability breaks its line).

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use guider_core::GridGeometry;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// The embedded font, registered with plotters as the `sans-serif` family.
static FONT_TTF: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
const FONT: &str = "sans-serif";

/// Grids with more cells than this on a side are max-pooled to at most this many.
pub const MAX_CELLS_PER_SIDE: usize = 900;
/// Smaller grids are enlarged by an integer factor to about this many pixels on the longer side.
pub const TARGET_MAP_PX: usize = 720;

/// Why a plot could not be written. Every message starts with the output path.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlotError {
    /// The belief slice does not hold one value per grid cell.
    #[error("{}: belief has {got} values but the {width}×{height} grid has {expected} cells", .path.display())]
    BeliefSize {
        /// The output path.
        path: PathBuf,
        /// Length of the belief slice.
        got: usize,
        /// `width · height`.
        expected: usize,
        /// Grid width (columns).
        width: usize,
        /// Grid height (rows).
        height: usize,
    },
    /// The grid geometry cannot be drawn: the resolution must be positive and finite and the
    /// origin finite.
    #[error("{}: cannot plot a grid with resolution {resolution} m and origin {origin:?}", .path.display())]
    Geometry {
        /// The output path.
        path: PathBuf,
        /// The offending cell size (m).
        resolution: f64,
        /// The grid origin (m).
        origin: [f64; 2],
    },
    /// plotters failed while drawing (for instance with the embedded font).
    #[error("{}: drawing failed: {message}", .path.display())]
    Draw {
        /// The output path.
        path: PathBuf,
        /// What plotters reported.
        message: String,
    },
    /// Encoding or writing the PNG file failed.
    #[error("{}: cannot write the PNG: {source}", .path.display())]
    Write {
        /// The output path.
        path: PathBuf,
        /// The encoder's or file system's error.
        #[source]
        source: image::ImageError,
    },
}

fn draw_err(path: &Path, e: impl std::fmt::Display) -> PlotError {
    PlotError::Draw {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Registers the embedded font once per process.
fn ensure_font(path: &Path) -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED
        .get_or_init(|| plotters::style::register_font(FONT, FontStyle::Normal, FONT_TTF).is_ok());
    if ok {
        Ok(())
    } else {
        Err(draw_err(
            path,
            "the embedded DejaVu Sans font could not be loaded",
        ))
    }
}

/// Encodes an RGB8 buffer as PNG.
fn write_png(path: &Path, buf: &[u8], (w, h): (u32, u32)) -> Result<(), PlotError> {
    let img = image::RgbImage::from_raw(w, h, buf.to_vec()).ok_or_else(|| PlotError::Write {
        path: path.to_path_buf(),
        source: image::ImageError::Parameter(image::error::ParameterError::from_kind(
            image::error::ParameterErrorKind::DimensionMismatch,
        )),
    })?;
    save_rgb(path, &img)
}

/// Writes an RGB image as PNG through [`guider_bag::atomic::save_png`].
fn save_rgb(path: &Path, img: &image::RgbImage) -> Result<(), PlotError> {
    guider_bag::atomic::save_png(path, img).map_err(|e| PlotError::Write {
        path: path.to_path_buf(),
        source: image::ImageError::IoError(e),
    })
}

fn font(size: u32) -> TextStyle<'static> {
    (FONT, size).into_font().color(&BLACK)
}

/// Axis tick label: the shortest decimal form after rounding to 1e-6 (so `2`, `2.5`, `0.05`,
/// never `2.0000000000000004` or `-0`).
fn tick_label(v: &f64) -> String {
    let r = (v * 1e6).round() / 1e6;
    format!("{}", r + 0.0)
}

// ---------------------------------------------------------------------------------------------
// Belief heat map
// ---------------------------------------------------------------------------------------------

const TITLE_H: u32 = 44;
const MAP_MARGIN: u32 = 12;
const X_LABEL_H: u32 = 50;
const Y_LABEL_W: u32 = 64;
const PANEL_W: u32 = 190;
const CB_LABEL_H: u32 = 26;
const CB_W: u32 = 22;
const LEGEND_ROW: u32 = 24;
const LEGEND_ROWS: u32 = 6;
/// Colour of cells without a value (NaN, or padding of the last pooled block).
const NO_DATA: RGBColor = RGBColor(128, 128, 128);
const PATH_COLOUR: RGBColor = RGBColor(0, 230, 255);
const PEAK_COLOUR: RGBColor = RGBColor(255, 225, 0);

/// Pixel layout of a belief figure, fixed by the grid geometry alone.
#[derive(Debug, Clone, Copy, PartialEq)]
struct BeliefLayout {
    /// Pooling factor `k` (cells per pixel block side).
    pool: usize,
    /// Displayed blocks per row and per column.
    cols: usize,
    rows: usize,
    /// Heat-map size in pixels.
    map_w: u32,
    map_h: u32,
    /// Colour-bar height in pixels.
    cb_h: u32,
    /// Whole image.
    width: u32,
    height: u32,
    /// Map-frame extent shown (m): `[x0, x1]`, `[y0, y1]`.
    x: [f64; 2],
    y: [f64; 2],
}

impl BeliefLayout {
    fn new(geom: &GridGeometry) -> Self {
        let (w, h) = (geom.width, geom.height);
        // An empty grid is shown as one grey cell.
        let (w, h) = if w == 0 || h == 0 { (1, 1) } else { (w, h) };
        let side = w.max(h);
        let pool = side.div_ceil(MAX_CELLS_PER_SIDE);
        let (cols, rows) = (w.div_ceil(pool), h.div_ceil(pool));
        // Pixels per displayed block: a whole number when blocks are large (crisp cells), else
        // fractional so that mid-sized grids still fill about TARGET_MAP_PX.
        let mut scale = (TARGET_MAP_PX as f64 / cols.max(rows) as f64).max(1.0);
        if scale >= 4.0 {
            scale = scale.floor();
        }
        let px = |n: usize| ((n as f64 * scale).round() as u32).max(1);
        let (map_w, map_h) = (px(cols), px(rows));
        let legend_h = 20 + LEGEND_ROWS * LEGEND_ROW;
        let cb_h = (map_h as i64 - (CB_LABEL_H + legend_h) as i64).clamp(120, 420) as u32;
        let left_h = TITLE_H + MAP_MARGIN + map_h + X_LABEL_H;
        let right_h = TITLE_H + MAP_MARGIN + CB_LABEL_H + cb_h + legend_h + MAP_MARGIN;
        let block = pool as f64 * geom.resolution;
        let [ox, oy] = geom.origin;
        Self {
            pool,
            cols,
            rows,
            map_w,
            map_h,
            cb_h,
            width: MAP_MARGIN + Y_LABEL_W + map_w + MAP_MARGIN + PANEL_W,
            height: left_h.max(right_h),
            x: [ox, ox + cols as f64 * block],
            y: [oy, oy + rows as f64 * block],
        }
    }

    /// Width of the left part (axes and heat map).
    fn map_panel_w(&self) -> u32 {
        MAP_MARGIN + Y_LABEL_W + self.map_w + MAP_MARGIN
    }

    /// Top-left pixel of the heat map in the image.
    #[cfg(test)]
    fn map_origin_px(&self) -> (i32, i32) {
        (
            (MAP_MARGIN + Y_LABEL_W) as i32,
            (TITLE_H + MAP_MARGIN) as i32,
        )
    }

    /// Image pixel of a map-frame point (not clipped).
    #[cfg(test)]
    fn pixel_of(&self, p: [f64; 2]) -> (i32, i32) {
        let (x0, y0) = self.map_origin_px();
        let fx = (p[0] - self.x[0]) / (self.x[1] - self.x[0]);
        let fy = (self.y[1] - p[1]) / (self.y[1] - self.y[0]);
        (
            x0 + (fx * self.map_w as f64) as i32,
            y0 + (fy * self.map_h as f64) as i32,
        )
    }
}

/// Max-pools a row-major grid (`width × height`, row 0 = lowest y) by `k`: block `(R, C)` holds
/// the largest non-NaN value of rows `R·k .. R·k+k`, columns `C·k .. C·k+k`, or NaN if none.
fn max_pool(belief: &[f32], width: usize, k: usize, cols: usize, rows: usize) -> Vec<f32> {
    let mut out = vec![f32::NAN; cols * rows];
    if width == 0 {
        return out;
    }
    for (r, row) in belief.chunks_exact(width).enumerate() {
        let dst = &mut out[(r / k) * cols..(r / k + 1) * cols];
        for (o, block) in dst.iter_mut().zip(row.chunks(k)) {
            // f32::max ignores a NaN operand.
            *o = block.iter().fold(*o, |a, &b| a.max(b));
        }
    }
    out
}

/// 256-entry inferno colour table (dark purple-black at 0, pale yellow at 1).
fn inferno_lut() -> &'static [[u8; 3]; 256] {
    static LUT: OnceLock<[[u8; 3]; 256]> = OnceLock::new();
    LUT.get_or_init(|| {
        let mut lut = [[0u8; 3]; 256];
        for (i, e) in lut.iter_mut().enumerate() {
            let c = colorous::INFERNO.eval_rational(i, 256);
            *e = [c.r, c.g, c.b];
        }
        lut
    })
}

/// Colour of a belief value on the fixed `0..1` scale (clamped); NaN is [`NO_DATA`].
fn heat_colour(v: f32) -> [u8; 3] {
    if v.is_nan() {
        return [NO_DATA.0, NO_DATA.1, NO_DATA.2];
    }
    inferno_lut()[(v.clamp(0.0, 1.0) * 255.0).round() as usize]
}

/// Clips segment `a → b` to the rectangle `[x0, x1] × [y0, y1]` (Liang–Barsky). Returns the
/// clipped end points and whether `a` was kept unchanged.
fn clip_segment(
    a: [f64; 2],
    b: [f64; 2],
    x: [f64; 2],
    y: [f64; 2],
) -> Option<([f64; 2], [f64; 2], bool)> {
    let d = [b[0] - a[0], b[1] - a[1]];
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-d[0], a[0] - x[0]),
        (d[0], x[1] - a[0]),
        (-d[1], a[1] - y[0]),
        (d[1], y[1] - a[1]),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    if t0 > t1 {
        return None;
    }
    let at = |t: f64| [a[0] + t * d[0], a[1] + t * d[1]];
    Some((at(t0), at(t1), t0 == 0.0))
}

/// Splits a path into polylines inside the rectangle, breaking at NaN points and where the
/// path leaves the rectangle.
fn clip_path(path: &[[f64; 2]], x: [f64; 2], y: [f64; 2]) -> Vec<Vec<(f64, f64)>> {
    let finite = |p: &[f64; 2]| p[0].is_finite() && p[1].is_finite();
    let mut lines: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut open = false; // whether the last line ends at the previous path point
    for pair in path.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        if !(finite(&a) && finite(&b)) {
            open = false;
            continue;
        }
        match clip_segment(a, b, x, y) {
            Some((ca, cb, a_kept)) => {
                if !(open && a_kept) {
                    lines.push(vec![(ca[0], ca[1])]);
                }
                lines
                    .last_mut()
                    .expect("a line was pushed")
                    .push((cb[0], cb[1]));
                open = cb == b;
            }
            None => open = false,
        }
    }
    lines
}

/// Draws a polyline given in image pixels with a square `size × size` brush stamped at every
/// pixel step along each segment. (plotters fills a wide polyline as one polygon, which blots
/// where the path has pixel-sized steps, and its 1-pixel lines drop end pixels of short
/// segments; this has neither problem.)
fn brush_path<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    pts: &[(i32, i32)],
    colour: RGBColor,
    size: i32,
) -> Result<(), String> {
    let lo = -(size - 1) / 2;
    let stamp = |x: i32, y: i32| -> Result<(), String> {
        for dy in lo..lo + size {
            for dx in lo..lo + size {
                area.draw_pixel((x + dx, y + dy), &colour)
                    .map_err(|e| e.to_string())?;
            }
        }
        Ok(())
    };
    if let Some(&(x, y)) = pts.first() {
        stamp(x, y)?;
    }
    for w in pts.windows(2) {
        let ((x0, y0), (x1, y1)) = (w[0], w[1]);
        let (dx, dy) = (i64::from(x1) - i64::from(x0), i64::from(y1) - i64::from(y0));
        let n = dx.abs().max(dy.abs());
        for i in 1..=n {
            // round(d · i / n), symmetric in the sign of d.
            let lerp = |d: i64| ((2 * d.abs() * i + n) / (2 * n) * d.signum()) as i32;
            stamp(x0 + lerp(dx), y0 + lerp(dy))?;
        }
    }
    Ok(())
}

fn inside(p: [f64; 2], x: [f64; 2], y: [f64; 2]) -> bool {
    p[0] >= x[0] && p[0] <= x[1] && p[1] >= y[0] && p[1] <= y[1]
}

/// Draws a yellow "X" with a dark outline centred on pixel `c`.
fn draw_cross<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    c: (i32, i32),
    half: i32,
) -> Result<(), String> {
    let arms = [
        [(c.0 - half, c.1 - half), (c.0 + half, c.1 + half)],
        [(c.0 - half, c.1 + half), (c.0 + half, c.1 - half)],
    ];
    for (colour, width) in [(BLACK, 7), (PEAK_COLOUR, 4)] {
        for arm in arms {
            area.draw(&PathElement::new(arm.to_vec(), colour.stroke_width(width)))
                .map_err(|e| e.to_string())?;
        }
    }
    Ok(())
}

/// Renders a belief over the map grid as a PNG heat map.
///
/// # Arguments
/// * `path` – output PNG file.
/// * `belief` – one value per cell, row-major with row 0 the lowest y (`GridGeometry`'s order);
///   drawn on a fixed `0..1` scale (values outside are clamped, NaN cells are grey).
/// * `geom` – the grid; axes show map-frame metres, x to the right and y up.
/// * `robot_path` – map-frame robot positions `[x, y]` (m) in time order, drawn as a cyan line
///   with the start as a white ring and the last position as a cyan dot; NaN points break the
///   line; may be empty.
/// * `peak` – map-frame point (m) marked with a yellow "X", if any.
/// * `title` – text above the figure.
///
/// # Returns
/// [`PlotError::BeliefSize`] if `belief.len() != geom.width · geom.height`,
/// [`PlotError::Geometry`] for a non-positive or non-finite resolution or a non-finite origin,
/// otherwise the drawing or writing error, if any.
///
/// The image is at most about `TARGET_MAP_PX + 360` pixels wide whatever the grid size: grids
/// larger than [`MAX_CELLS_PER_SIDE`] cells per side are max-pooled.
pub fn belief_png(
    path: &Path,
    belief: &[f32],
    geom: &GridGeometry,
    robot_path: &[[f64; 2]],
    peak: Option<[f64; 2]>,
    title: &str,
) -> Result<(), PlotError> {
    if belief.len() != geom.len() {
        return Err(PlotError::BeliefSize {
            path: path.to_path_buf(),
            got: belief.len(),
            expected: geom.len(),
            width: geom.width,
            height: geom.height,
        });
    }
    let res_ok = geom.resolution > 0.0 && geom.resolution.is_finite();
    if !(res_ok && geom.origin.iter().all(|v| v.is_finite())) {
        return Err(PlotError::Geometry {
            path: path.to_path_buf(),
            resolution: geom.resolution,
            origin: geom.origin,
        });
    }
    ensure_font(path)?;
    let lay = BeliefLayout::new(geom);
    let pooled = max_pool(belief, geom.width, lay.pool, lay.cols, lay.rows);
    let max_value = belief.iter().copied().fold(f32::NAN, f32::max);

    let mut buf = vec![255u8; lay.width as usize * lay.height as usize * 3];
    {
        let root =
            BitMapBackend::with_buffer(&mut buf, (lay.width, lay.height)).into_drawing_area();
        draw_belief(&root, &lay, &pooled, max_value, robot_path, peak, title)
            .map_err(|e| draw_err(path, e))?;
        root.present().map_err(|e| draw_err(path, e))?;
    }
    write_png(path, &buf, (lay.width, lay.height))
}

fn draw_belief<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    lay: &BeliefLayout,
    pooled: &[f32],
    max_value: f32,
    robot_path: &[[f64; 2]],
    peak: Option<[f64; 2]>,
    title: &str,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    root.draw_text(
        title,
        &font(22).pos(Pos::new(HPos::Center, VPos::Center)),
        (lay.width as i32 / 2, TITLE_H as i32 / 2 + 2),
    )
    .map_err(e)?;

    // Axes and heat map.
    let (left, _) = root.split_horizontally(lay.map_panel_w());
    let (_, map_area) = left.split_vertically(TITLE_H);
    let bottom = lay.height - TITLE_H - MAP_MARGIN - lay.map_h - X_LABEL_H;
    let mut chart = ChartBuilder::on(&map_area)
        .margin_top(MAP_MARGIN)
        .margin_left(MAP_MARGIN)
        .margin_right(MAP_MARGIN)
        .margin_bottom(bottom)
        .x_label_area_size(X_LABEL_H)
        .y_label_area_size(Y_LABEL_W)
        .build_cartesian_2d(lay.x[0]..lay.x[1], lay.y[0]..lay.y[1])
        .map_err(e)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(8)
        .y_labels(8)
        .x_label_formatter(&tick_label)
        .y_label_formatter(&tick_label)
        .label_style(font(14))
        .axis_desc_style(font(17))
        .x_desc("x (m)")
        .y_desc("y (m)")
        .draw()
        .map_err(e)?;

    let plot = chart.plotting_area().strip_coord_spec();
    let (pw, ph) = plot.dim_in_pixel();
    let mut heat = vec![0u8; pw as usize * ph as usize * 3];
    for (py, line) in heat.chunks_exact_mut(pw as usize * 3).enumerate() {
        // Image row 0 is the top, that is the highest grid row.
        let row = lay.rows - 1 - (py * lay.rows / ph as usize).min(lay.rows - 1);
        let src = &pooled[row * lay.cols..(row + 1) * lay.cols];
        for (px, rgb) in line.chunks_exact_mut(3).enumerate() {
            let col = (px * lay.cols / pw as usize).min(lay.cols - 1);
            rgb.copy_from_slice(&heat_colour(src[col]));
        }
    }
    let bitmap = BitMapElement::with_owned_buffer((0, 0), (pw, ph), heat)
        .ok_or("heat-map buffer has the wrong size")?;
    plot.draw(&bitmap).map_err(e)?;

    // Robot path, start and last position.
    let lines = clip_path(robot_path, lay.x, lay.y);
    let pixel_lines: Vec<Vec<(i32, i32)>> = lines
        .iter()
        .map(|l| l.iter().map(|p| chart.backend_coord(p)).collect())
        .collect();
    for (colour, size) in [(BLACK, 4), (PATH_COLOUR, 2)] {
        for line in &pixel_lines {
            brush_path(root, line, colour, size)?;
        }
    }
    let finite: Vec<[f64; 2]> = robot_path
        .iter()
        .copied()
        .filter(|p| p[0].is_finite() && p[1].is_finite())
        .collect();
    if let Some(&last) = finite.last().filter(|p| inside(**p, lay.x, lay.y)) {
        let c = (last[0], last[1]);
        chart
            .draw_series([
                Circle::new(c, 6, PATH_COLOUR.filled()),
                Circle::new(c, 6, BLACK.stroke_width(2)),
            ])
            .map_err(e)?;
    }
    if let Some(&start) = finite.first().filter(|p| inside(**p, lay.x, lay.y)) {
        let c = (start[0], start[1]);
        chart
            .draw_series([
                Circle::new(c, 7, BLACK.stroke_width(5)),
                Circle::new(c, 7, WHITE.stroke_width(2)),
            ])
            .map_err(e)?;
    }
    if let Some(p) = peak.filter(|p| inside(*p, lay.x, lay.y)) {
        draw_cross(root, chart.backend_coord(&(p[0], p[1])), 10)?;
    }

    // Colour bar.
    let cb_x = lay.map_panel_w() as i32 + 14;
    let label_y = (TITLE_H + MAP_MARGIN) as i32;
    let cb_top = label_y + CB_LABEL_H as i32;
    let cb_h = lay.cb_h as i32;
    root.draw_text("belief", &font(15), (cb_x, label_y))
        .map_err(e)?;
    for i in 0..cb_h {
        let v = 1.0 - i as f32 / (cb_h - 1) as f32;
        let [r, g, b] = heat_colour(v);
        root.draw(&Rectangle::new(
            [(cb_x, cb_top + i), (cb_x + CB_W as i32, cb_top + i + 1)],
            RGBColor(r, g, b).filled(),
        ))
        .map_err(e)?;
    }
    root.draw(&Rectangle::new(
        [(cb_x, cb_top), (cb_x + CB_W as i32, cb_top + cb_h)],
        BLACK.stroke_width(1),
    ))
    .map_err(e)?;
    let tick_x = cb_x + CB_W as i32;
    for k in 0..=4 {
        let v = k as f64 / 4.0;
        let y = cb_top + ((1.0 - v) * (cb_h - 1) as f64).round() as i32;
        root.draw(&PathElement::new(
            vec![(tick_x, y), (tick_x + 5, y)],
            BLACK.stroke_width(1),
        ))
        .map_err(e)?;
        root.draw_text(
            &format!("{v:.2}"),
            &font(13).pos(Pos::new(HPos::Left, VPos::Center)),
            (tick_x + 8, y),
        )
        .map_err(e)?;
    }

    // Legend under the colour bar.
    let mut y = cb_top + cb_h + 28;
    let text_x = cb_x + 34;
    let mid = |y: i32| (cb_x + 12, y);
    let text = |s: &str, y: i32| {
        root.draw_text(
            s,
            &font(14).pos(Pos::new(HPos::Left, VPos::Center)),
            (text_x, y),
        )
        .map_err(e)
    };
    let max_text = if max_value.is_nan() {
        "max: none".to_string()
    } else {
        format!("max: {max_value:.3}")
    };
    root.draw_text(
        &max_text,
        &font(14).pos(Pos::new(HPos::Left, VPos::Center)),
        (cb_x, y),
    )
    .map_err(e)?;
    y += LEGEND_ROW as i32;
    if lay.pool > 1 {
        root.draw_text(
            &format!("{k}×{k} cells per pixel (max)", k = lay.pool),
            &font(12).pos(Pos::new(HPos::Left, VPos::Center)),
            (cb_x, y),
        )
        .map_err(e)?;
        y += LEGEND_ROW as i32;
    }
    if !lines.is_empty() || !finite.is_empty() {
        for (colour, size) in [(BLACK, 4), (PATH_COLOUR, 2)] {
            brush_path(root, &[(cb_x, y), (cb_x + 24, y)], colour, size)?;
        }
        text("robot path", y)?;
        y += LEGEND_ROW as i32;
        root.draw(&Circle::new(mid(y), 7, BLACK.stroke_width(5)))
            .map_err(e)?;
        root.draw(&Circle::new(mid(y), 7, WHITE.stroke_width(2)))
            .map_err(e)?;
        text("start", y)?;
        y += LEGEND_ROW as i32;
        root.draw(&Circle::new(mid(y), 6, PATH_COLOUR.filled()))
            .map_err(e)?;
        root.draw(&Circle::new(mid(y), 6, BLACK.stroke_width(2)))
            .map_err(e)?;
        text("robot (last)", y)?;
        y += LEGEND_ROW as i32;
    }
    if peak.is_some() {
        draw_cross(root, mid(y), 7)?;
        text("peak", y)?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Probability evolution
// ---------------------------------------------------------------------------------------------

/// Size of a probability figure in pixels.
pub const PROBS_SIZE: (u32, u32) = (1280, 600);
const EVENT_LEVELS: usize = 3;
const EVENT_ROW: i32 = 18;
const LEGEND_MAX_TEXT: u32 = 260;
/// Series longer than this many points per pixel column are decimated.
const POINTS_PER_PX: usize = 4;
const Y_RANGE: [f64; 2] = [-0.02, 1.02];
const EVENT_COLOUR: RGBColor = RGBColor(70, 70, 70);

fn series_colour(i: usize) -> RGBColor {
    let c = colorous::TABLEAU10[i % colorous::TABLEAU10.len()];
    RGBColor(c.r, c.g, c.b)
}

/// Splits `(t, p)` into runs of finite points; a NaN time or value ends a run.
fn finite_runs(t: &[f64], p: &[f64]) -> Vec<Vec<(f64, f64)>> {
    let mut runs = Vec::new();
    let mut run = Vec::new();
    for (&t, &p) in t.iter().zip(p) {
        if t.is_finite() && p.is_finite() {
            run.push((t, p.clamp(Y_RANGE[0], Y_RANGE[1])));
        } else if !run.is_empty() {
            runs.push(std::mem::take(&mut run));
        }
    }
    if !run.is_empty() {
        runs.push(run);
    }
    runs
}

/// Keeps at most four points per bucket of `ceil(n / buckets)` consecutive points: the first,
/// the lowest, the highest and the last, in their original order; a bucket whose values span
/// less than `min_dy` (about one pixel) keeps its first point only. The run's last point is
/// always kept. Runs of at most four points per bucket are kept whole. Finally a point closer
/// than `min_dx` in time and `min_dy` in value to the last kept one is dropped (sub-pixel steps
/// draw as blots with thick lines).
fn decimate(run: Vec<(f64, f64)>, buckets: usize, min_dx: f64, min_dy: f64) -> Vec<(f64, f64)> {
    let buckets = buckets.max(1);
    if run.len() <= POINTS_PER_PX * buckets {
        return drop_sub_pixel(run, min_dx, min_dy);
    }
    let chunk = run.len().div_ceil(buckets);
    let mut out = Vec::with_capacity(4 * buckets);
    for (base, c) in run.chunks(chunk).enumerate().map(|(i, c)| (i * chunk, c)) {
        let (mut lo, mut hi) = (0, 0);
        for (i, &(_, p)) in c.iter().enumerate() {
            if p < c[lo].1 {
                lo = i;
            }
            if p > c[hi].1 {
                hi = i;
            }
        }
        if c[hi].1 - c[lo].1 < min_dy {
            out.push(c[0]);
            continue;
        }
        let mut idx = [0, lo.min(hi), lo.max(hi), c.len() - 1];
        idx.sort_unstable();
        let mut last = usize::MAX;
        for i in idx {
            if i != last {
                out.push(run[base + i]);
                last = i;
            }
        }
    }
    let end = run[run.len() - 1];
    if out.last() != Some(&end) {
        out.push(end);
    }
    drop_sub_pixel(out, min_dx, min_dy)
}

/// Drops points within `min_dx` and `min_dy` of the previously kept point; keeps the last.
fn drop_sub_pixel(run: Vec<(f64, f64)>, min_dx: f64, min_dy: f64) -> Vec<(f64, f64)> {
    let Some(&end) = run.last() else { return run };
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(run.len());
    for p in run {
        match out.last() {
            Some(q) if (p.0 - q.0).abs() < min_dx && (p.1 - q.1).abs() < min_dy => {}
            _ => out.push(p),
        }
    }
    if out.last() != Some(&end) {
        if out.len() > 1 {
            out.pop();
        }
        out.push(end);
    }
    out
}

/// A chart with time (s) on x and probability on y.
type ProbsChart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The probability chart on `area` with `band` pixels above the plot for event labels.
fn build_probs_chart<'a, DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    band: u32,
    t: [f64; 2],
) -> Result<ProbsChart<'a, DB>, DrawingAreaErrorKind<DB::ErrorType>> {
    ChartBuilder::on(area)
        .margin_top(MAP_MARGIN + band)
        .margin_left(MAP_MARGIN)
        .margin_right(MAP_MARGIN)
        .margin_bottom(MAP_MARGIN)
        .x_label_area_size(50)
        .y_label_area_size(58)
        .build_cartesian_2d(t[0]..t[1], Y_RANGE[0]..Y_RANGE[1])
}

/// Label rows for events sorted by pixel position, given `(x, label width)` each; a label sits
/// right of its line at `x + 4`. Working from the right, each label takes the lowest row where
/// it ends before the next label of that row begins (or, when every row is taken, the row whose
/// next label begins furthest right). Earlier events thus sit on higher rows, so no label
/// crosses the tick that joins a later label's row to the plot.
fn event_rows(spans: &[(i32, i32)], max_rows: usize) -> Vec<usize> {
    let max_rows = max_rows.max(1);
    let mut row_start = vec![i32::MAX; max_rows];
    let mut rows = vec![0; spans.len()];
    for (i, &(x, w)) in spans.iter().enumerate().rev() {
        let end = x + 4 + w + 8;
        let row = (0..max_rows)
            .find(|&r| end < row_start[r])
            .unwrap_or_else(|| {
                (0..max_rows)
                    .max_by_key(|&r| (row_start[r], usize::MAX - r))
                    .unwrap_or(0)
            });
        row_start[row] = x;
        rows[i] = row;
    }
    rows
}

/// Shortens `s` with "…" until it is at most `max_px` wide in `style`.
fn fit_text<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    s: &str,
    style: &TextStyle,
    max_px: u32,
) -> String {
    let width = |s: &str| {
        area.estimate_text_size(s, style)
            .map(|(w, _)| w)
            .unwrap_or(0)
    };
    if width(s) <= max_px {
        return s.to_string();
    }
    let mut chars: Vec<char> = s.chars().collect();
    while !chars.is_empty() {
        chars.pop();
        let t: String = chars.iter().chain(['…'].iter()).collect();
        if width(&t) <= max_px {
            return t;
        }
    }
    "…".to_string()
}

/// Renders object probabilities over time as a PNG line chart of [`PROBS_SIZE`] pixels.
///
/// # Arguments
/// * `path` – output PNG file.
/// * `t` – sample times (s), shared by all series, normally increasing.
/// * `ids` – one legend label per series (a missing label reads `series i`).
/// * `series` – probabilities in `0..1`, one vector per object, aligned with `t` (the shorter
///   of the two lengths is used); NaN values break the line, values outside `[-0.02, 1.02]` are
///   clamped to the frame.
/// * `events` – `(time (s), label)` pairs drawn as dashed vertical lines labelled above the plot
///   (cue times); non-finite times are skipped.
/// * `title` – text above the figure.
///
/// The time axis spans the finite sample and event times (`0..1` s when there are none).
/// Series with more than four points per pixel column are decimated to the first, lowest,
/// highest and last point of each column, so 20 000 ticks draw as fast as 2 000.
///
/// # Returns
/// The drawing or writing error, if any.
pub fn probs_png(
    path: &Path,
    t: &[f64],
    ids: &[String],
    series: &[Vec<f64>],
    events: &[(f64, String)],
    title: &str,
) -> Result<(), PlotError> {
    series_png(
        path,
        t,
        ids,
        series,
        events,
        title,
        ("time (s)", "probability"),
    )
}

/// [`probs_png`] with other axis labels `(x, y)` (the same `0..1` y range), e.g. shares per
/// benchmark scene.
pub fn series_png(
    path: &Path,
    t: &[f64],
    ids: &[String],
    series: &[Vec<f64>],
    events: &[(f64, String)],
    title: &str,
    axes: (&str, &str),
) -> Result<(), PlotError> {
    ensure_font(path)?;
    let (w, h) = PROBS_SIZE;
    let mut buf = vec![255u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        draw_probs(&root, t, ids, series, events, title, axes).map_err(|e| draw_err(path, e))?;
        root.present().map_err(|e| draw_err(path, e))?;
    }
    write_png(path, &buf, (w, h))
}

fn draw_probs<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    t: &[f64],
    ids: &[String],
    series: &[Vec<f64>],
    events: &[(f64, String)],
    title: &str,
    axes: (&str, &str),
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let (width, _) = root.dim_in_pixel();
    root.fill(&WHITE).map_err(e)?;
    root.draw_text(
        title,
        &font(22).pos(Pos::new(HPos::Center, VPos::Center)),
        (width as i32 / 2, TITLE_H as i32 / 2 + 2),
    )
    .map_err(e)?;

    // Legend labels decide the width of the right panel.
    let legend_style = font(14);
    let labels: Vec<String> = (0..series.len())
        .map(|i| {
            let s = ids.get(i).cloned().unwrap_or_else(|| format!("series {i}"));
            fit_text(root, &s, &legend_style, LEGEND_MAX_TEXT)
        })
        .collect();
    let text_w = labels
        .iter()
        .map(|s| {
            root.estimate_text_size(s, &legend_style)
                .map(|(w, _)| w)
                .unwrap_or(0)
        })
        .max()
        .unwrap_or(0);
    let legend_w = (text_w + 60).clamp(140, LEGEND_MAX_TEXT + 60);

    // Time range over finite samples and events.
    let n_used = series
        .iter()
        .map(|s| s.len().min(t.len()))
        .max()
        .unwrap_or(0);
    let times = t[..n_used]
        .iter()
        .copied()
        .chain(events.iter().map(|ev| ev.0))
        .filter(|v| v.is_finite());
    let (mut t0, mut t1) = times.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    if t0 > t1 {
        // No finite time at all.
        (t0, t1) = (0.0, 1.0);
    } else if t1 - t0 < 1e-9 {
        (t0, t1) = (t0 - 0.5, t1 + 0.5);
    }
    let mut events: Vec<&(f64, String)> = events.iter().filter(|ev| ev.0.is_finite()).collect();
    events.sort_by(|a, b| a.0.total_cmp(&b.0));
    let event_style = font(13).color(&EVENT_COLOUR);

    let (left, right) = root.split_horizontally(width - legend_w);
    let (_, chart_area) = left.split_vertically(TITLE_H);
    // The band above the plot holds as many label rows as the events need; x positions do not
    // depend on it, so a provisional chart tells where the labels go.
    let provisional = build_probs_chart(&chart_area, 0, [t0, t1]).map_err(e)?;
    let spans: Vec<(i32, i32)> = events
        .iter()
        .map(|(time, label)| {
            let x = provisional.backend_coord(&(*time, 0.0)).0;
            let w = root
                .estimate_text_size(label, &event_style)
                .map(|(w, _)| w as i32)
                .unwrap_or(0);
            (x, w)
        })
        .collect();
    let rows = event_rows(&spans, EVENT_LEVELS);
    let event_band = rows
        .iter()
        .max()
        .map_or(0, |&r| (r as u32 + 1) * EVENT_ROW as u32 + 6);
    let mut chart = build_probs_chart(&chart_area, event_band, [t0, t1]).map_err(e)?;
    chart
        .configure_mesh()
        .x_labels(12)
        .y_labels(6)
        .x_label_formatter(&tick_label)
        .y_label_formatter(&|v: &f64| format!("{v:.1}"))
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(RGBColor(220, 220, 220))
        .label_style(font(14))
        .axis_desc_style(font(17))
        .x_desc(axes.0)
        .y_desc(axes.1)
        .draw()
        .map_err(e)?;
    let (plot_w, plot_h) = chart.plotting_area().dim_in_pixel();

    // Cue times: dashed lines across the plot, labels above it, right of a short tick.
    let plot_top = chart.backend_coord(&(t0, Y_RANGE[1])).1;
    for (((time, label), &(x, _)), &row) in events.iter().zip(&spans).zip(&rows) {
        chart
            .draw_series(DashedLineSeries::new(
                [(*time, Y_RANGE[0]), (*time, Y_RANGE[1])],
                7,
                5,
                EVENT_COLOUR.stroke_width(2),
            ))
            .map_err(e)?;
        let y = plot_top - 4 - row as i32 * EVENT_ROW;
        root.draw(&PathElement::new(
            vec![(x, y - EVENT_ROW + 4), (x, plot_top)],
            EVENT_COLOUR.stroke_width(1),
        ))
        .map_err(e)?;
        root.draw_text(
            label,
            &event_style.pos(Pos::new(HPos::Left, VPos::Bottom)),
            (x + 4, y),
        )
        .map_err(e)?;
    }

    // One line per object.
    let px_t = (t1 - t0) / plot_w.max(1) as f64;
    let px_p = (Y_RANGE[1] - Y_RANGE[0]) / plot_h.max(1) as f64;
    for (i, s) in series.iter().enumerate() {
        let colour = series_colour(i);
        for run in finite_runs(t, s) {
            let run = decimate(run, plot_w as usize, px_t, px_p);
            if run.len() == 1 {
                chart
                    .draw_series(std::iter::once(Circle::new(run[0], 2, colour.filled())))
                    .map_err(e)?;
            } else {
                let pixels: Vec<(i32, i32)> = run.iter().map(|p| chart.backend_coord(p)).collect();
                brush_path(root, &pixels, colour, 2)?;
            }
        }
    }

    // Legend panel.
    let (_, legend) = right.split_vertically(TITLE_H + MAP_MARGIN + event_band);
    let rows_fit = ((legend.dim_in_pixel().1 as i32 - 20) / 22).max(1) as usize;
    let shown = if labels.len() > rows_fit {
        rows_fit - 1
    } else {
        labels.len()
    };
    for (i, label) in labels.iter().take(shown).enumerate() {
        let y = 10 + i as i32 * 22;
        legend
            .draw(&PathElement::new(
                vec![(4, y), (30, y)],
                series_colour(i).stroke_width(3),
            ))
            .map_err(e)?;
        legend
            .draw_text(
                label,
                &legend_style.pos(Pos::new(HPos::Left, VPos::Center)),
                (38, y),
            )
            .map_err(e)?;
    }
    if shown < labels.len() {
        let y = 10 + shown as i32 * 22;
        legend
            .draw_text(
                &format!("… {} more", labels.len() - shown),
                &legend_style.pos(Pos::new(HPos::Left, VPos::Center)),
                (38, y),
            )
            .map_err(e)?;
    }
    Ok(())
}

/// Writes an image-sized map (a saliency or probability stage) as an inferno heat image on the
/// fixed `0..1` scale (values above 1, possible after the cascade's λ_in boosts, show as 1), one
/// pixel per image pixel so it overlays the RGB frame.
pub fn image_map_png(
    path: &Path,
    map: &guider_core::vision::FloatMap,
    _title: &str,
) -> Result<(), PlotError> {
    let mut img = image::RgbImage::new(map.width, map.height);
    for (px, &v) in img.pixels_mut().zip(&map.data) {
        *px = image::Rgb(heat_colour(v));
    }
    save_rgb(path, &img)
}

/// Writes the RGB frame with each prompt (projected cluster centroid) marked by a yellow cross
/// with a dark outline.
pub fn prompts_png(
    path: &Path,
    rgb: &guider_core::vision::RgbImage,
    prompts: &[[f64; 2]],
) -> Result<(), PlotError> {
    let mut img = image::RgbImage::new(rgb.width, rgb.height);
    for (px, c) in img.pixels_mut().zip(&rgb.data) {
        *px = image::Rgb(*c);
    }
    let (w, h) = (rgb.width as i64, rgb.height as i64);
    let mut put = |u: i64, v: i64, c: [u8; 3]| {
        if u >= 0 && v >= 0 && u < w && v < h {
            img.put_pixel(u as u32, v as u32, image::Rgb(c));
        }
    };
    for p in prompts {
        if !(p[0].is_finite() && p[1].is_finite()) {
            continue;
        }
        let (u, v) = (p[0].round() as i64, p[1].round() as i64);
        for (colour, reach, width) in [([20, 20, 20], 7, 1), ([255, 220, 0], 6, 0)] {
            for d in -reach..=reach {
                for t in -width..=width {
                    put(u + d, v + d + t, colour);
                    put(u + d, v - d + t, colour);
                }
            }
        }
    }
    save_rgb(path, &img)
}

/// A distinct colour per cluster label (grey for noise, −1).
pub fn label_colour(label: i32) -> [u8; 3] {
    if label < 0 {
        return [128, 128, 128];
    }
    let c = colorous::TABLEAU10[label as usize % colorous::TABLEAU10.len()];
    [c.r, c.g, c.b]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn yellowish(p: &image::Rgb<u8>) -> bool {
        p[0] > 200 && p[1] > 170 && p[2] < 90
    }

    fn count_in(
        img: &image::RgbImage,
        c: (i32, i32),
        r: i32,
        f: impl Fn(&image::Rgb<u8>) -> bool,
    ) -> usize {
        let mut n = 0;
        for y in c.1 - r..=c.1 + r {
            for x in c.0 - r..=c.0 + r {
                if x >= 0
                    && y >= 0
                    && (x as u32) < img.width()
                    && (y as u32) < img.height()
                    && f(img.get_pixel(x as u32, y as u32))
                {
                    n += 1;
                }
            }
        }
        n
    }

    fn geom(w: usize, h: usize) -> GridGeometry {
        GridGeometry {
            width: w,
            height: h,
            resolution: 0.1,
            origin: [-2.0, 1.0],
        }
    }

    /// A hot blob near the top-right of a 40×30 grid, zero elsewhere.
    fn blob(g: &GridGeometry, centre: [f64; 2]) -> Vec<f32> {
        (0..g.len())
            .map(|i| {
                let [x, y] = g.centre(i);
                let d2 = (x - centre[0]).powi(2) + (y - centre[1]).powi(2);
                (-d2 / (2.0 * 0.3f64.powi(2))).exp() as f32
            })
            .collect()
    }

    #[test]
    fn belief_png_has_expected_size_y_up_heat_and_a_yellow_peak() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("belief.png");
        let g = geom(40, 30);
        let hot = [1.0, 3.3]; // upper right (grid spans x −2..2, y 1..4)
        let belief = blob(&g, hot);
        let path = [
            [-1.5, 1.5],
            [-1.0, 2.0],
            [0.0, 2.5],
            [f64::NAN, 0.0],
            [0.5, 2.8],
        ];
        let peak = [-1.5, 3.5]; // upper left, where the belief is ~0 (dark)
        belief_png(&out, &belief, &g, &path, Some(peak), "test belief").unwrap();

        let lay = BeliefLayout::new(&g);
        let img = image::open(&out).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (lay.width, lay.height));
        assert_eq!((lay.map_w, lay.map_h), (720, 540));

        // The hot spot is bright at its map position and dark at its mirror image in y
        // (row 0 must be at the bottom).
        let p = img.get_pixel(lay.pixel_of(hot).0 as u32, lay.pixel_of(hot).1 as u32);
        assert!(p[0] > 230 && p[1] > 200, "hot spot colour {p:?}");
        let m = lay.pixel_of([hot[0], 1.0 + 4.0 - hot[1]]);
        let p = img.get_pixel(m.0 as u32, m.1 as u32);
        assert!(p[0] < 60 && p[1] < 60, "mirror of the hot spot {p:?}");

        // The yellow X on a dark background.
        let c = lay.pixel_of(peak);
        let yellow = count_in(&img, c, 10, yellowish);
        assert!(yellow > 30, "only {yellow} yellow pixels around the peak");
        // The robot path is cyan somewhere along its first segment.
        let a = lay.pixel_of([-1.25, 1.75]);
        let cyan = count_in(&img, a, 3, |p| p[0] < 80 && p[1] > 180 && p[2] > 200);
        assert!(cyan > 0, "no cyan near the robot path");
    }

    #[test]
    fn large_grid_is_max_pooled_and_a_single_hot_cell_survives() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("big.png");
        let g = GridGeometry {
            width: 4000,
            height: 4000,
            resolution: 0.05,
            origin: [0.0, 0.0],
        };
        let mut belief = vec![0.0f32; g.len()];
        let cell = 1234 * 4000 + 2345;
        belief[cell] = 1.0;
        belief_png(&out, &belief, &g, &[], None, "big").unwrap();
        let lay = BeliefLayout::new(&g);
        assert_eq!(lay.pool, 5);
        assert!(lay.map_w <= MAX_CELLS_PER_SIDE as u32 && lay.width <= 1200 && lay.height <= 1000);
        let img = image::open(&out).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (lay.width, lay.height));
        let (x, y) = lay.pixel_of(g.centre(cell));
        let bright = count_in(&img, (x, y), 1, |p| p[0] > 230 && p[1] > 230);
        assert!(bright > 0, "the hot cell vanished");
    }

    #[test]
    fn max_pool_keeps_the_block_maximum_and_ignores_nan() {
        // 5×3 grid pooled by 2 → 3×2 blocks.
        #[rustfmt::skip]
        let b = [
            0.1, 0.2, 0.3, 0.4, 0.5,
            f32::NAN, 0.9, 0.0, 0.0, f32::NAN,
            0.0, 0.0, 0.7, 0.0, f32::NAN,
        ];
        let p = max_pool(&b, 5, 2, 3, 2);
        assert_eq!(&p[..3], &[0.9, 0.4, 0.5]);
        assert_eq!(&p[3..5], &[0.0, 0.7]);
        assert!(p[5].is_nan());
    }

    #[test]
    fn clip_path_keeps_the_inside_and_breaks_at_exits() {
        let (x, y) = ([0.0, 1.0], [0.0, 1.0]);
        let lines = clip_path(&[[0.5, 0.5], [1.5, 0.5], [0.5, 0.2], [0.2, 0.2]], x, y);
        assert_eq!(lines.len(), 2);
        assert_eq!(lines[0], vec![(0.5, 0.5), (1.0, 0.5)]);
        assert_eq!(lines[1].last(), Some(&(0.2, 0.2)));
        assert_eq!(lines[1].len(), 3);
        assert!(clip_path(&[[2.0, 2.0], [3.0, 3.0]], x, y).is_empty());
    }

    #[test]
    fn empty_and_nan_inputs_draw_axes_without_error() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("empty.png");
        belief_png(&out, &[], &geom(0, 0), &[], None, "").unwrap();
        assert!(image::open(&out).is_ok());
        let g = geom(3, 2);
        belief_png(
            &out,
            &[f32::NAN; 6],
            &g,
            &[[f64::NAN, f64::NAN]],
            Some([f64::NAN, 0.0]),
            "nan",
        )
        .unwrap();
        probs_png(&out, &[], &[], &[], &[], "").unwrap();
        probs_png(
            &out,
            &[0.0],
            &["a".into()],
            &[vec![]],
            &[(f64::NAN, "x".into())],
            "one",
        )
        .unwrap();
        probs_png(
            &out,
            &[0.0, 1.0, 2.0],
            &[],
            &[vec![f64::NAN, 0.5, f64::NAN]],
            &[],
            "nan",
        )
        .unwrap();
        let img = image::open(&out).unwrap();
        assert_eq!((img.width(), img.height()), PROBS_SIZE);
    }

    #[test]
    fn probs_png_draws_every_series_and_events_quickly() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("probs.png");
        let n = 20_000;
        let t: Vec<f64> = (0..n).map(|k| k as f64 * 0.01).collect();
        let ids: Vec<String> = ["yellow_cube", "blue_cube", "drill"]
            .map(String::from)
            .to_vec();
        let series: Vec<Vec<f64>> = (0..3)
            .map(|i| {
                t.iter()
                    .map(|&s| 0.5 + 0.45 * (s * 0.05 + i as f64 * 2.0).sin())
                    .collect()
            })
            .collect();
        let events = vec![
            (50.0, "cue: go to R3".to_string()),
            (51.0, "cue 2".to_string()),
            (150.0, "grasp".to_string()),
        ];
        let start = std::time::Instant::now();
        probs_png(&out, &t, &ids, &series, &events, "probabilities").unwrap();
        let elapsed = start.elapsed();
        let img = image::open(&out).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), PROBS_SIZE);
        for i in 0..3 {
            let RGBColor(r, g, b) = series_colour(i);
            let n = img.pixels().filter(|p| p.0 == [r, g, b]).count();
            assert!(n > 500, "series {i}: {n} pixels of its colour");
        }
        assert!(elapsed.as_secs_f64() < 2.0, "took {elapsed:?}");
    }

    #[test]
    fn decimation_keeps_extremes() {
        let mut run: Vec<(f64, f64)> = (0..10_000).map(|k| (k as f64, 0.5)).collect();
        run[4321].1 = 1.0;
        run[777].1 = 0.0;
        let d = decimate(run, 100, 1.0, 0.01);
        assert!(d.len() <= 100 + 2 * 3 + 1, "{} points", d.len());
        assert!(d.contains(&(4321.0, 1.0)) && d.contains(&(777.0, 0.0)));
        assert!(d.contains(&(0.0, 0.5)) && d.contains(&(9999.0, 0.5)));
        assert!(d.windows(2).all(|w| w[0].0 < w[1].0));
        let short: Vec<(f64, f64)> = (0..50).map(|k| (k as f64, 0.1)).collect();
        assert_eq!(decimate(short.clone(), 100, 0.5, 0.01), short);
        // Sub-pixel steps go, the last point stays.
        let dense: Vec<(f64, f64)> = (0..=10).map(|k| (k as f64 * 0.1, 0.0)).collect();
        assert_eq!(
            decimate(dense, 100, 0.5, 0.01),
            vec![(0.0, 0.0), (0.5, 0.0), (1.0, 0.0)]
        );
    }

    #[test]
    fn event_labels_stack_earlier_events_higher() {
        // Far apart: all on row 0. Close together: the earlier one goes up.
        assert_eq!(
            event_rows(&[(100, 50), (400, 50), (800, 50)], 3),
            vec![0, 0, 0]
        );
        assert_eq!(
            event_rows(&[(100, 50), (120, 50), (140, 50)], 3),
            vec![2, 1, 0]
        );
        assert_eq!(
            event_rows(&[(100, 50), (120, 50), (400, 50)], 3),
            vec![1, 0, 0]
        );
        // More crowded than the rows allow: still a valid row each.
        assert!(event_rows(&[(0, 90); 6], 3).iter().all(|&r| r < 3));
        assert!(event_rows(&[], 3).is_empty());
    }

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(tick_label(&2.0000000000000004), "2");
        assert_eq!(tick_label(&-0.0), "0");
        assert_eq!(tick_label(&2.5), "2.5");
        assert_eq!(tick_label(&0.05), "0.05");
    }

    #[test]
    fn errors_name_the_output_path() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("wrong.png");
        let err = belief_png(&out, &[0.0; 5], &geom(3, 2), &[], None, "").unwrap_err();
        assert!(matches!(
            err,
            PlotError::BeliefSize {
                got: 5,
                expected: 6,
                ..
            }
        ));
        assert!(
            err.to_string().starts_with(&out.display().to_string()),
            "{err}"
        );
        let mut bad = geom(3, 2);
        bad.resolution = f64::NAN;
        let err = belief_png(&out, &[0.0; 6], &bad, &[], None, "").unwrap_err();
        assert!(matches!(err, PlotError::Geometry { .. }), "{err}");
        let missing = dir.path().join("no/such/dir/p.png");
        let err = probs_png(&missing, &[], &[], &[], &[], "").unwrap_err();
        assert!(matches!(err, PlotError::Write { .. }));
        assert!(err.to_string().contains("no/such/dir/p.png"), "{err}");
    }
}

/// One panel of [`ablation_png`]: per variant, `[estimate, lower, upper]` of the median paired
/// difference (variant − base), or `None` when the variant has no pair there.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Panel title (metric and unit).
    pub title: String,
    /// One entry per variant, in the order of the names.
    pub rows: Vec<Option<[f64; 3]>>,
}

const ABLATION_PANEL_W: u32 = 620;
const ABLATION_ROW_H: u32 = 26;
const ABLATION_NAME_W: u32 = 300;

/// A forest plot of an ablation: a panel per (phase, metric) in a 2 × 2 grid, a row per variant
/// with the median paired difference to the base (dot) and its bootstrap interval (bar); the
/// dashed line is "no change". Rows without pairs stay empty.
pub fn ablation_png(path: &Path, names: &[String], panels: &[Panel]) -> Result<(), PlotError> {
    ensure_font(path)?;
    let rows = names.len().max(1) as u32;
    let panel_h = TITLE_H + X_LABEL_H + rows * ABLATION_ROW_H + 10;
    let cols = 2u32;
    let grid_rows = (panels.len() as u32).div_ceil(cols).max(1);
    let (w, h) = (cols * ABLATION_PANEL_W, grid_rows * panel_h);
    let mut buf = vec![255u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| draw_err(path, e))?;
        let areas = root.split_evenly((grid_rows as usize, cols as usize));
        for (area, panel) in areas.iter().zip(panels) {
            draw_forest(area, names, panel).map_err(|e| draw_err(path, e))?;
        }
        root.present().map_err(|e| draw_err(path, e))?;
    }
    write_png(path, &buf, (w, h))
}

fn draw_forest<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    names: &[String],
    panel: &Panel,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let n = names.len().max(1);
    let finite: Vec<f64> = panel
        .rows
        .iter()
        .flatten()
        .flat_map(|r| r.iter().copied())
        .filter(|v| v.is_finite())
        .collect();
    let lo = finite.iter().copied().fold(0.0f64, f64::min);
    let hi = finite.iter().copied().fold(0.0f64, f64::max);
    let pad = ((hi - lo) * 0.08).max(0.5);
    let (x0, x1) = (lo - pad, hi + pad);
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, font(18))
        .margin(8)
        .x_label_area_size(X_LABEL_H - 10)
        .y_label_area_size(ABLATION_NAME_W - 80)
        .build_cartesian_2d(x0..x1, -0.5f64..(n as f64 - 0.5))
        .map_err(e)?;
    let label = |v: &f64| -> String {
        let k = v.round();
        if (v - k).abs() > 1e-6 || k < 0.0 {
            return String::new();
        }
        // Row 0 at the top.
        let i = n - 1 - k as usize;
        names
            .get(i)
            .map(|s| s.chars().take(34).collect())
            .unwrap_or_default()
    };
    chart
        .configure_mesh()
        .disable_y_mesh()
        .x_labels(8)
        .y_labels(n * 2 + 1)
        .x_label_formatter(&tick_label)
        .y_label_formatter(&label)
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(RGBColor(225, 225, 225))
        .label_style(font(13))
        .axis_desc_style(font(14))
        .x_desc("variant − base (median paired difference, 95 % bootstrap CI)")
        .draw()
        .map_err(e)?;
    chart
        .draw_series(DashedLineSeries::new(
            [(0.0, -0.5), (0.0, n as f64 - 0.5)],
            6,
            4,
            RGBColor(90, 90, 90).stroke_width(1),
        ))
        .map_err(e)?;
    for (i, r) in panel.rows.iter().enumerate() {
        let Some([est, l, u]) = *r else {
            continue;
        };
        let y = (n - 1 - i) as f64;
        let colour = RGBColor(31, 119, 180);
        if l.is_finite() && u.is_finite() {
            chart
                .draw_series(LineSeries::new([(l, y), (u, y)], colour.stroke_width(3)))
                .map_err(e)?;
        }
        if est.is_finite() {
            chart
                .draw_series([Circle::new((est, y), 5, colour.filled())])
                .map_err(e)?;
        }
    }
    Ok(())
}

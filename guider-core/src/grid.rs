//! The map grid: geometry, the ternary occupancy grid and its object/wall classification.

/// Geometry of a 2-D grid in the map frame. Row 0 is the lowest y (as in
/// `nav_msgs/OccupancyGrid`); cell `(row, col)` has index `row · width + col` and its centre at
/// `origin + ((col + ½)·res, (row + ½)·res)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridGeometry {
    /// Number of columns.
    pub width: usize,
    /// Number of rows.
    pub height: usize,
    /// Cell size Δ_cell (m).
    pub resolution: f64,
    /// Map-frame position of the lower-left corner of cell (0, 0) (m).
    pub origin: [f64; 2],
}

impl GridGeometry {
    /// Number of cells.
    pub fn len(&self) -> usize {
        self.width * self.height
    }
    /// Whether the grid has no cell.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Centre of a cell in the map frame (m).
    #[inline]
    pub fn centre(&self, cell: usize) -> [f64; 2] {
        let (r, c) = (cell / self.width, cell % self.width);
        [
            self.origin[0] + (c as f64 + 0.5) * self.resolution,
            self.origin[1] + (r as f64 + 0.5) * self.resolution,
        ]
    }
    /// The cell holding a map-frame point, if inside the grid.
    pub fn cell_at(&self, x: f64, y: f64) -> Option<usize> {
        let c = ((x - self.origin[0]) / self.resolution).floor();
        let r = ((y - self.origin[1]) / self.resolution).floor();
        if c >= 0.0 && r >= 0.0 && (c as usize) < self.width && (r as usize) < self.height {
            Some(r as usize * self.width + c as usize)
        } else {
            None
        }
    }
    /// Inclusive cell-index window `(r0, r1, c0, c1)` covering the disk of radius `radius` (m)
    /// around `(x, y)`, clipped to the grid; `None` if it misses the grid.
    pub fn window(&self, x: f64, y: f64, radius: f64) -> Option<(usize, usize, usize, usize)> {
        let fc0 = ((x - radius - self.origin[0]) / self.resolution).floor();
        let fc1 = ((x + radius - self.origin[0]) / self.resolution).floor();
        let fr0 = ((y - radius - self.origin[1]) / self.resolution).floor();
        let fr1 = ((y + radius - self.origin[1]) / self.resolution).floor();
        let (w, h) = (self.width as f64, self.height as f64);
        if !(fc1 >= 0.0 && fr1 >= 0.0 && fc0 < w && fr0 < h) {
            return None;
        }
        let c0 = fc0.max(0.0) as usize;
        let r0 = fr0.max(0.0) as usize;
        let c1 = fc1.min(w - 1.0) as usize;
        let r1 = fr1.min(h - 1.0) as usize;
        Some((r0, r1, c0, c1))
    }
}

/// Ternary occupancy as in ROS map_server: `-1` unknown, `0` free, `1` occupied.
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyGrid {
    /// The geometry.
    pub geometry: GridGeometry,
    /// One value per cell, row-major, row 0 = lowest y.
    pub occ: Vec<i8>,
}

/// What an occupancy cell is taken to be.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CellClass {
    /// Free space.
    Free,
    /// Unknown.
    Unknown,
    /// Occupied, part of a large structure (wall, shelf row): not an interaction candidate.
    Wall,
    /// Occupied, part of a small isolated component: a potential interaction candidate.
    Object,
}

/// The map and its classification, shared read-only with every stage at setup.
#[derive(Debug, Clone)]
pub struct MapContext {
    /// The occupancy grid.
    pub grid: OccupancyGrid,
    /// Class per cell.
    pub classes: Vec<CellClass>,
}

impl MapContext {
    /// Classifies occupied cells: an 8-connected component of occupied cells whose bounding box
    /// has both sides `<= object_max_extent` (m) is an object, any other occupied cell a wall.
    pub fn new(grid: OccupancyGrid, object_max_extent: f64) -> Self {
        let g = grid.geometry;
        let mut classes: Vec<CellClass> = grid
            .occ
            .iter()
            .map(|&o| match o {
                0 => CellClass::Free,
                1 => CellClass::Wall,
                _ => CellClass::Unknown,
            })
            .collect();
        let mut seen = vec![false; g.len()];
        let mut stack = Vec::new();
        let mut component = Vec::new();
        for start in 0..g.len() {
            if grid.occ[start] != 1 || seen[start] {
                continue;
            }
            seen[start] = true;
            stack.push(start);
            component.clear();
            let (mut r0, mut r1, mut c0, mut c1) = (usize::MAX, 0, usize::MAX, 0);
            while let Some(i) = stack.pop() {
                component.push(i);
                let (r, c) = (i / g.width, i % g.width);
                r0 = r0.min(r);
                r1 = r1.max(r);
                c0 = c0.min(c);
                c1 = c1.max(c);
                for dr in -1i64..=1 {
                    for dc in -1i64..=1 {
                        let (nr, nc) = (r as i64 + dr, c as i64 + dc);
                        if nr < 0 || nc < 0 || nr >= g.height as i64 || nc >= g.width as i64 {
                            continue;
                        }
                        let n = nr as usize * g.width + nc as usize;
                        if grid.occ[n] == 1 && !seen[n] {
                            seen[n] = true;
                            stack.push(n);
                        }
                    }
                }
            }
            let ext_x = (c1 - c0 + 1) as f64 * g.resolution;
            let ext_y = (r1 - r0 + 1) as f64 * g.resolution;
            if ext_x <= object_max_extent + 1e-9 && ext_y <= object_max_extent + 1e-9 {
                for &i in &component {
                    classes[i] = CellClass::Object;
                }
            }
        }
        Self { grid, classes }
    }

    /// The geometry.
    pub fn geometry(&self) -> &GridGeometry {
        &self.grid.geometry
    }

    /// Whether a cell is occupied (wall or object).
    #[inline]
    pub fn occupied(&self, cell: usize) -> bool {
        matches!(self.classes[cell], CellClass::Wall | CellClass::Object)
    }

    /// Whether a cell may hold the peak of a navigation layer: known free space (issue 14: the
    /// peak is never on an occupied cell, nor on an unknown one outside the known map).
    #[inline]
    pub fn peak_eligible(&self, cell: usize) -> bool {
        self.classes[cell] == CellClass::Free
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn geom(w: usize, h: usize) -> GridGeometry {
        GridGeometry {
            width: w,
            height: h,
            resolution: 0.05,
            origin: [-1.0, 2.0],
        }
    }

    #[test]
    fn centre_and_cell_at_round_trip() {
        let g = geom(10, 7);
        for cell in 0..g.len() {
            let [x, y] = g.centre(cell);
            assert_eq!(g.cell_at(x, y), Some(cell));
        }
        assert_eq!(g.centre(0), [-0.975, 2.025]);
        assert_eq!(g.cell_at(-1.01, 2.1), None);
    }

    #[test]
    fn small_components_are_objects_large_ones_walls() {
        let g = geom(20, 10);
        let mut occ = vec![0i8; g.len()];
        for c in 0..20 {
            occ[c] = 1; // a 1 m wall along row 0
        }
        occ[5 * 20 + 5] = 1; // a 5 cm object
        occ[5 * 20 + 6] = 1;
        occ[9 * 20 + 19] = -1;
        let m = MapContext::new(OccupancyGrid { geometry: g, occ }, 0.5);
        assert_eq!(m.classes[3], CellClass::Wall);
        assert_eq!(m.classes[5 * 20 + 5], CellClass::Object);
        assert_eq!(m.classes[5 * 20 + 6], CellClass::Object);
        assert_eq!(m.classes[9 * 20 + 19], CellClass::Unknown);
        assert_eq!(m.classes[4 * 20 + 4], CellClass::Free);
    }
}

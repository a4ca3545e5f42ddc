//! The candidate objects every feasibility check judges: the 8-connected components of the merged
//! instance mask F (paper §"Logical Constraints and Tool Affordances": "for every object mask").
//!
//! Several prompts on one object give overlapping masks that merge into one component of F
//! ("multiple prompts landing on the same item naturally collapse into one continuous mask"), so
//! the components, not the raw per-prompt masks, are the objects. Components are ordered by their
//! first pixel in row-major order.

use guider_core::vision::Mask;

/// The 8-connected components of `mask`, each as its own mask, ordered by first pixel.
pub fn components(mask: &Mask) -> Vec<Mask> {
    let (w, h) = (mask.width as i64, mask.height as i64);
    let mut label = vec![u32::MAX; mask.data.len()];
    let mut out = Vec::new();
    let mut stack = Vec::new();
    for start in 0..mask.data.len() {
        if !mask.data[start] || label[start] != u32::MAX {
            continue;
        }
        let id = out.len() as u32;
        let mut comp = Mask::empty(mask.width, mask.height);
        label[start] = id;
        stack.push(start);
        while let Some(i) = stack.pop() {
            comp.data[i] = true;
            let (u, v) = ((i as i64) % w, (i as i64) / w);
            for dv in -1..=1 {
                for du in -1..=1 {
                    let (nu, nv) = (u + du, v + dv);
                    if nu < 0 || nv < 0 || nu >= w || nv >= h {
                        continue;
                    }
                    let n = (nv * w + nu) as usize;
                    if mask.data[n] && label[n] == u32::MAX {
                        label[n] = id;
                        stack.push(n);
                    }
                }
            }
        }
        out.push(comp);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn diagonal_pixels_connect_and_order_is_by_first_pixel() {
        // 4 × 3:  X . . X
        //         . X . X
        //         . . . .
        let mut m = Mask::empty(4, 3);
        for i in [0, 3, 5, 7] {
            m.data[i] = true;
        }
        let c = components(&m);
        assert_eq!(c.len(), 2);
        assert_eq!(c[0].count(), 2, "(0,0) and (1,1) touch diagonally");
        assert!(c[0].data[0] && c[0].data[5]);
        assert!(c[1].data[3] && c[1].data[7]);
        assert!(components(&Mask::empty(5, 5)).is_empty());
    }
}

//! Catenary geometry: where the nodes, elements, droppers and supports are, before any statics.
//!
//! All wires share one grid of stations along the track: the supports, the dropper positions and
//! the stitch clamps are stations, and every interval between two of them is cut into the fewest
//! equal elements no longer than `mesh.element_length`. The contact and messenger wires have a
//! node at every station; a stitch wire has nodes between its two clamps, and its end nodes share
//! the vertical motion of the messenger node they are clamped to (they keep their own rotation:
//! the clamp is a pin).

use super::mesh::WireKind;
use super::params::{station_grid, CatenaryParams, WireParams};

/// What holds a node vertically in the statics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Role {
    /// Free to move (wire interior, steady arm, stitch interior).
    Free,
    /// A wire end at a terminating support, held at this height.
    End(f64),
    /// The messenger at an interior support, held at this height in the statics (a support
    /// spring, if any, is installed at it and acts only in the dynamics).
    MessengerSupport(f64),
    /// A stitch-wire end: moves with this messenger node.
    ClampedTo(usize),
}

/// A wire node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct GeoNode {
    /// Station along the track [m].
    pub x: f64,
    /// Which wire.
    pub wire: WireKind,
    /// Vertical restraint.
    pub role: Role,
}

/// A wire element between two nodes of the same wire.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct GeoElement {
    /// Left and right node.
    pub nodes: [usize; 2],
    /// Section of the wire.
    pub wire: WireParams,
    /// Horizontal tension [N]: constant along a wire between junctions because every dropper
    /// is vertical; the messenger between two stitch clamps carries its tension minus the
    /// stitch wire's.
    pub horizontal_tension: f64,
}

/// A dropper between an upper (messenger or stitch) node and a contact-wire node at the same x.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct GeoDropper {
    /// Station [m].
    pub x: f64,
    /// Span index.
    pub span: usize,
    /// Index within the span.
    pub index_in_span: usize,
    /// Upper node.
    pub upper: usize,
    /// Contact-wire node.
    pub lower: usize,
    /// Design height of the contact wire here [m] (pre-sag included).
    pub target_z: f64,
}

/// A support (registration point).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct GeoSupport {
    /// Station [m].
    pub x: f64,
    /// Contact-wire node (the steady arm's).
    pub contact: usize,
    /// Messenger node.
    pub messenger: usize,
    /// First or last support: the wires end here.
    pub is_end: bool,
}

/// The whole layout.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Layout {
    /// Nodes sorted by `x`; at equal `x`: contact, messenger, stitch.
    pub nodes: Vec<GeoNode>,
    /// Elements of all wires.
    pub elements: Vec<GeoElement>,
    /// Droppers sorted by `x`.
    pub droppers: Vec<GeoDropper>,
    /// Supports sorted by `x`.
    pub supports: Vec<GeoSupport>,
}

impl Layout {
    /// The node whose vertical motion `node` follows (itself unless it is a stitch-wire end).
    pub fn owner(&self, node: usize) -> usize {
        match self.nodes[node].role {
            Role::ClampedTo(m) => m,
            _ => node,
        }
    }
}

/// Index of the station at `x` (which must be one).
fn station(grid: &[f64], x: f64) -> usize {
    let i = grid.partition_point(|&g| g < x - 1e-7);
    debug_assert!((grid[i] - x).abs() < 1e-7, "station {x} not on grid");
    i
}

/// Lays the catenary out. `p` must be valid.
pub(crate) fn layout(p: &CatenaryParams) -> Layout {
    let grid = station_grid(p);
    let support_x = p.support_positions();
    let n_st = grid.len();
    let z_contact_end = p.contact_height;
    let z_messenger_support = p.contact_height + p.encumbrance;
    let support_station = |k: usize| station(&grid, support_x[k]);
    let is_support: Vec<Option<usize>> = {
        let mut v = vec![None; n_st];
        for k in 0..=p.n_spans {
            v[support_station(k)] = Some(k);
        }
        v
    };
    // Stitch ranges as station intervals [lo, hi] per interior support.
    let stitch_ranges: Vec<(usize, usize)> = match &p.stitch_wire {
        Some(s) => (1..p.n_spans)
            .map(|k| {
                let c = support_x[k];
                (
                    station(&grid, c - 0.5 * s.length),
                    station(&grid, c + 0.5 * s.length),
                )
            })
            .collect(),
        None => Vec::new(),
    };
    let stitch_at = |i: usize| {
        stitch_ranges
            .iter()
            .position(|&(lo, hi)| i >= lo && i <= hi)
    };

    let mut nodes = Vec::with_capacity(3 * n_st);
    let mut contact = Vec::with_capacity(n_st);
    let mut messenger = Vec::with_capacity(n_st);
    let mut stitch: Vec<Vec<usize>> = vec![Vec::new(); stitch_ranges.len()];
    for (i, &x) in grid.iter().enumerate() {
        let end = i == 0 || i == n_st - 1;
        contact.push(nodes.len());
        nodes.push(GeoNode {
            x,
            wire: WireKind::Contact,
            role: if end {
                Role::End(z_contact_end)
            } else {
                Role::Free
            },
        });
        let m = nodes.len();
        messenger.push(m);
        nodes.push(GeoNode {
            x,
            wire: WireKind::Messenger,
            role: match (end, is_support[i]) {
                (true, _) => Role::End(z_messenger_support),
                (false, Some(_)) => Role::MessengerSupport(z_messenger_support),
                (false, None) => Role::Free,
            },
        });
        if let Some(s) = stitch_at(i) {
            let (lo, hi) = stitch_ranges[s];
            stitch[s].push(nodes.len());
            nodes.push(GeoNode {
                x,
                wire: WireKind::Stitch,
                role: if i == lo || i == hi {
                    Role::ClampedTo(m)
                } else {
                    Role::Free
                },
            });
        }
    }

    let mut elements = Vec::with_capacity(3 * n_st);
    let cw = p.contact_wire;
    for w in contact.windows(2) {
        elements.push(GeoElement {
            nodes: [w[0], w[1]],
            wire: cw,
            horizontal_tension: cw.tension,
        });
    }
    let mw = p.messenger_wire;
    for (i, w) in messenger.windows(2).enumerate() {
        // Element between stations i and i+1 lies under a stitch wire if both ends do.
        let under_stitch = stitch_ranges.iter().any(|&(lo, hi)| i >= lo && i < hi);
        let relief = match (&p.stitch_wire, under_stitch) {
            (Some(s), true) => s.wire.tension,
            _ => 0.0,
        };
        elements.push(GeoElement {
            nodes: [w[0], w[1]],
            wire: mw,
            horizontal_tension: mw.tension - relief,
        });
    }
    if let Some(s) = &p.stitch_wire {
        for sn in &stitch {
            for w in sn.windows(2) {
                elements.push(GeoElement {
                    nodes: [w[0], w[1]],
                    wire: s.wire,
                    horizontal_tension: s.wire.tension,
                });
            }
        }
    }

    let mut droppers = Vec::new();
    let mut errors = p.dropper_height_errors().into_iter();
    for k in 0..p.n_spans {
        let lk = p.span_length_of(k);
        for (j, d) in p.dropper_positions_in(k).into_iter().enumerate() {
            let x = support_x[k] + d;
            let i = station(&grid, x);
            let upper = match stitch_at(i) {
                Some(s) => stitch[s][i - stitch_ranges[s].0],
                None => messenger[i],
            };
            droppers.push(GeoDropper {
                x,
                span: k,
                index_in_span: j,
                upper,
                lower: contact[i],
                target_z: design_target(p, k, j, lk, d, errors.next().unwrap_or(0.0)),
            });
        }
    }

    let supports = (0..=p.n_spans)
        .map(|k| {
            let i = support_station(k);
            GeoSupport {
                x: grid[i],
                contact: contact[i],
                messenger: messenger[i],
                is_end: k == 0 || k == p.n_spans,
            }
        })
        .collect();

    Layout {
        nodes,
        elements,
        droppers,
        supports,
    }
}

/// Shape-finding target of dropper `j` of span `k` (at `d` in a span of length `lk`): the
/// pre-sag design height, plus the design offset when the line gives offsets, plus the drawn
/// error. Without offsets the sum is the one before they existed, bit for bit.
fn design_target(p: &CatenaryParams, k: usize, j: usize, lk: f64, d: f64, error: f64) -> f64 {
    match &p.height_offsets {
        Some(o) => p.design_height_in_span(lk, d) + o[k][j] + error,
        None => p.design_height_in_span(lk, d) + error,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stations_include_layout_points_and_respect_element_length() {
        let p = CatenaryParams::wuhan_guangzhou();
        let g = station_grid(&p);
        assert!((g[0] - 0.0).abs() < 1e-12 && (g[g.len() - 1] - 1000.0).abs() < 1e-9);
        for w in g.windows(2) {
            assert!(w[1] - w[0] <= 0.5 + 1e-12 && w[1] - w[0] > 0.3);
        }
        for x in [50.0, 41.0, 59.0, 54.5, 95.5, 61.0 + 1.0 / 3.0] {
            let i = station(&g, x);
            assert!((g[i] - x).abs() < 1e-9);
        }
    }

    #[test]
    fn droppers_near_supports_hang_from_stitch_wires() {
        let p = CatenaryParams::wuhan_guangzhou();
        let lay = layout(&p);
        assert_eq!(lay.droppers.len(), 7 * 20);
        for d in &lay.droppers {
            let up = lay.nodes[d.upper];
            let near_interior =
                (d.span > 0 && d.index_in_span == 0) || (d.span < 19 && d.index_in_span == 6);
            let expected = if near_interior {
                WireKind::Stitch
            } else {
                WireKind::Messenger
            };
            assert_eq!(
                up.wire, expected,
                "dropper {} of span {}",
                d.index_in_span, d.span
            );
            assert!((up.x - d.x).abs() < 1e-9 && (lay.nodes[d.lower].x - d.x).abs() < 1e-9);
        }
        // 19 stitch wires, each clamped at both ends to the messenger.
        let clamped = lay
            .nodes
            .iter()
            .filter(|n| matches!(n.role, Role::ClampedTo(_)))
            .count();
        assert_eq!(clamped, 2 * 19);
        // The messenger under a stitch wire carries 21 − 3.5 kN.
        let relieved = lay
            .elements
            .iter()
            .filter(|e| e.wire == p.messenger_wire && e.horizontal_tension < 21_000.0)
            .count();
        assert_eq!(relieved, 19 * 36);
    }
}

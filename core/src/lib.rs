//! # geosketch-core
//!
//! The model of geosketch: a layer-cake of geological events over a grid of columns, after
//! Paper B and Paper C of Natali's thesis.
//!
//! - [`Scene`]: the grid, the [`Material`]s and the ordered list of [`Event`]s (constant
//!   layers, rivers, areas, sequences, sea level, faults), oldest first; [`stroke`]s are the
//!   curves the user sketched, measured with the plane geometry of [`geometry`].
//! - [`Model`]: the evaluated scene. Each column is an ascending list of [`Interval`]s built
//!   by the column semantics in [`column`](mod@column); columns are kept per tile, and
//!   [`Model::update`] re-evaluates only the tiles an edit can change, in parallel, stage by
//!   stage between [`fault`]s, with [`compaction`] at the end. The GPU engine (feature `gpu`)
//!   follows the same evaluation plan.
//! - Files: scene JSON ([`json`]) for people and scripts, and `.gsk` ([`gsk`]), a checked
//!   binary container, both read and written through [`file`](mod@file).
//!
//! The rules are described in the repository's `docs/design.md` (column semantics, faults,
//! compaction, incremental evaluation) and `docs/formats.md` (the files).
//!
//! ```
//! use geosketch_core::{Model, json::scene_from_json};
//!
//! let scene = scene_from_json(r##"{
//!   "geosketch": 1,
//!   "grid": {"columns": [100, 100], "size": [1000.0, 1000.0, 300.0]},
//!   "materials": [{"name": "sand", "color": "#e6c35c", "lithology": "sandstone"},
//!                 {"name": "water", "color": "#3d7fd9", "opacity": 0.3, "lithology": "water"}],
//!   "events": [
//!     {"kind": "layer", "thickness": 40.0, "material": "sand"},
//!     {"kind": "river", "path": [[0, 505], [1000, 505]], "width": 100.0, "depth": 20.0, "fill": "water"}]
//! }"##)?;
//! let model = Model::new(scene)?;
//! // On the centreline (a column centre here) the river cut 20 m into the sand and filled the
//! // cut with water.
//! let column = model.column_at(500.0, 505.0).expect("inside the box");
//! assert_eq!(column.len(), 2);
//! assert!(column[1].is_water());
//! assert_eq!((column[0].top, column[1].top), (20.0, 40.0));
//! # Ok::<(), geosketch_core::Error>(())
//! ```

pub mod annotation;
pub mod backdrop;
pub mod baseline;
pub mod column;
pub mod compact;
pub mod compaction;
mod error;
pub mod event;
pub mod fault;
pub mod file;
pub mod geometry;
#[cfg(feature = "gpu")]
pub mod gpu;
pub mod grid;
pub mod gsk;
pub mod guide;
mod imprint;
pub mod interchange;
pub mod journal;
pub mod json;
pub mod legend;
pub mod material;
pub mod merge;
mod model;
pub mod pattern;
mod plan;
pub mod scene;
pub mod section;
mod stacking;
pub mod story;
pub mod stroke;
pub mod svg;

pub use column::{Interval, LayerId};
pub use error::Error;
pub use event::{Event, EventKind, EventUid};
pub use grid::Grid;
pub use material::{Lithology, Material, MaterialId, Rgb};
pub use model::{Model, UpdateStats, release_spare_memory};
pub use scene::Scene;
pub use stroke::NEUTRAL_PRESSURE;

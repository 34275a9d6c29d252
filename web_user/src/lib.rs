//! A person as the user: `web_user` serves the user protocol (`docs/USER_PROTOCOL.md`) on one
//! side and a web page on the other, so a person corrects the robot's paths in a browser
//! (`docs/WEB_USER.md`).
//!
//! * [`server`]: HTTP and the WebSocket (axum on tokio, on a thread of their own), the session
//!   token (403 without it), loopback by default.
//! * [`session`]: what the person sees now, shared by the iceoryx2 side and every tab; which
//!   tab controls it; reconnects.
//! * [`page`]: the page's messages and what the server does with them.
//! * [`snap`]: via-points and strokes → lattice paths, shortest under the presented weights.
//! * [`picture`]: the map and the weight layer as PNG images, paths as polylines.
//! * [`record`]: what the person did, one JSON line per answer.
//! * [`model`]: the person as a `UserModel`: each CORRECT waits for the page's answer.
//! * `assets/`: the page's HTML, JavaScript and CSS, embedded in the binary (no build step,
//!   no CDN).

pub mod model;
pub mod page;
pub mod picture;
pub mod record;
pub mod server;
pub mod session;
pub mod setup;
pub mod snap;

pub use model::WebUser;
pub use record::{read_records, Action, ActionRecord};
pub use session::Session;
pub use setup::{setup, WebArgs, WebSetup};
pub use snap::{Edit, SnapError, Snapped, Snapper};

//! Errors of the renderer (bad camera, noise model or scene); rendering itself cannot fail.

use guider_core::ParamError;

/// Why a render could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RenderError {
    /// The camera's intrinsics or pose are unusable.
    #[error("camera: {0}")]
    Camera(String),
    /// A depth-noise parameter is out of range.
    #[error("depth noise: {0}")]
    Noise(#[from] ParamError),
    /// An object of the scene is malformed (the message names it).
    #[error("scene: {0}")]
    Scene(String),
}

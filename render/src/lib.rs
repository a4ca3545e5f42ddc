//! placeholder: the renderer is being written

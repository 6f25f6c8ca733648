//! seagrasp-vision (in progress)

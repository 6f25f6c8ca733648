//! seagrasp-ranging (in progress)

//! [`Cause`]: the underlying error a seagrasp error keeps as its `source`.
//!
//! seagrasp's error enums are `Clone` and `PartialEq` (tests and callers compare them), which
//! `std::io::Error`, parser errors and most other causes are not. `Cause` holds any cause behind
//! an `Arc` so that the enum can still derive both: two causes are equal when their messages
//! are (the message is what a user sees; the type and kind are there to inspect, through
//! [`Cause::get`] or [`Cause::downcast_ref`]).

use std::error::Error;
use std::fmt;
use std::sync::Arc;

/// A shared, comparable error cause. Its `Display` and `source()` are the wrapped error's, so
/// in an error chain it stands for that error.
#[derive(Clone)]
pub struct Cause(Arc<dyn Error + Send + Sync + 'static>);

impl Cause {
    /// Keeps `error` as a cause.
    pub fn new(error: impl Error + Send + Sync + 'static) -> Self {
        Self(Arc::new(error))
    }

    /// The wrapped error.
    pub fn get(&self) -> &(dyn Error + Send + Sync + 'static) {
        &*self.0
    }

    /// The wrapped error as `T`, if it is one (e.g. `std::io::Error` to read its kind).
    pub fn downcast_ref<T: Error + 'static>(&self) -> Option<&T> {
        self.0.downcast_ref::<T>()
    }
}

impl fmt::Debug for Cause {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(&*self.0, f)
    }
}

impl fmt::Display for Cause {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(&*self.0, f)
    }
}

impl Error for Cause {
    fn source(&self) -> Option<&(dyn Error + 'static)> {
        self.0.source()
    }
}

/// Causes compare by their messages.
impl PartialEq for Cause {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.0, &other.0) || self.0.to_string() == other.0.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cause_shows_and_compares_as_its_error_and_downcasts_to_it() {
        let io = || std::io::Error::new(std::io::ErrorKind::NotFound, "no such file");
        let c = Cause::new(io());
        assert_eq!(c.to_string(), "no such file");
        assert_eq!(c, Cause::new(io()));
        assert_ne!(c, Cause::new(std::io::Error::other("other")));
        assert_eq!(
            c.downcast_ref::<std::io::Error>().map(std::io::Error::kind),
            Some(std::io::ErrorKind::NotFound)
        );
        assert!(c.downcast_ref::<std::fmt::Error>().is_none());
        assert_eq!(c.clone(), c);
    }
}

//! [`Recent`]: the small most-recently-used cache of composed scenes and rendered frames.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};

use crate::error::Result;

/// A bounded cache of the most recently used values by index.
///
/// Values are made outside the lock, and a value that another thread is making meanwhile is
/// made again rather than waited for: the loader's workers are rayon threads, and a worker
/// asking for a frame may be running, on its stack, a piece of another worker's render
/// (rayon steals work while a thread waits), so waiting for that render could wait for
/// itself. Both copies are equal: every value is a pure function of its index.
///
/// A few entries only: a linear scan of a deque is the recency list.
pub(super) struct Recent<V> {
    capacity: usize,
    /// Most recently used first.
    slots: Mutex<VecDeque<(u64, Arc<V>)>>,
}

impl<V> Recent<V> {
    pub(super) fn new(capacity: usize) -> Recent<V> {
        Recent {
            capacity,
            slots: Mutex::new(VecDeque::new()),
        }
    }

    fn lock(&self) -> MutexGuard<'_, VecDeque<(u64, Arc<V>)>> {
        self.slots.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// The value of `key` if it is cached, made the most recently used.
    pub(super) fn get(&self, key: u64) -> Option<Arc<V>> {
        let mut slots = self.lock();
        let p = slots.iter().position(|(k, _)| *k == key)?;
        let entry = slots.remove(p).expect("found above");
        let v = Arc::clone(&entry.1);
        slots.push_front(entry);
        Some(v)
    }

    /// The value of `key`: cached, or made here and cached.
    pub(super) fn get_or_make(&self, key: u64, make: impl FnOnce() -> Result<V>) -> Result<Arc<V>> {
        if let Some(v) = self.get(key) {
            return Ok(v);
        }
        let v = Arc::new(make()?);
        let mut slots = self.lock();
        // Another thread may have cached its copy meanwhile: keep one.
        if let Some(p) = slots.iter().position(|(k, _)| *k == key) {
            slots.remove(p);
        }
        slots.push_front((key, Arc::clone(&v)));
        slots.truncate(self.capacity);
        Ok(v)
    }
}

//! Caller-provided, fixed-capacity storage.
//!
//! A [`World`](crate::World) never allocates. Every array it uses comes from the caller at
//! creation, as a [`Storage`] family: [`Borrowed`] slices (static buffers on an embedded
//! target, or arrays owned by the caller) or, with the `alloc` feature, [`Owned`] boxed
//! slices allocated once by [`WorldBuffers::with_capacity`](crate::WorldBuffers).

use core::marker::PhantomData;
use core::ops::{Deref, DerefMut};

use crate::error::{Error, Result, Store};

/// A family of buffer types: given an element type, the buffer that holds it.
pub trait Storage {
    /// The buffer holding elements of type `T` (plain data, so a world can be stepped by
    /// the threads of the feature `parallel`).
    type Buf<T: Copy + Send + Sync + 'static>: Deref<Target = [T]> + DerefMut + Send + Sync;
}

/// Storage made of slices borrowed from the caller for `'a`.
pub struct Borrowed<'a>(PhantomData<&'a mut ()>);

impl<'a> Storage for Borrowed<'a> {
    type Buf<T: Copy + Send + Sync + 'static> = &'a mut [T];
}

/// Storage made of boxed slices, allocated once at creation (feature `alloc`).
#[cfg(feature = "alloc")]
pub struct Owned;

#[cfg(feature = "alloc")]
impl Storage for Owned {
    type Buf<T: Copy + Send + Sync + 'static> = alloc::boxed::Box<[T]>;
}

/// A vector of fixed capacity over a caller-provided buffer. Pushing past the capacity
/// returns [`Error::CapacityExceeded`]; nothing is ever reallocated.
pub struct Pool<B> {
    buf: B,
    len: usize,
    store: Store,
}

impl<T: Copy + 'static, B: Deref<Target = [T]> + DerefMut> Pool<B> {
    /// Wrap an (initialised) buffer; the pool starts empty.
    pub fn new(buf: B, store: Store) -> Self {
        Pool { buf, len: 0, store }
    }

    /// Number of entries in use.
    #[inline]
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when empty.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Fixed capacity.
    #[inline]
    pub fn capacity(&self) -> usize {
        self.buf.len()
    }

    /// Append `value`, returning its index.
    pub fn push(&mut self, value: T) -> Result<usize> {
        if self.len >= self.buf.len() {
            return Err(Error::CapacityExceeded {
                store: self.store,
                capacity: self.buf.len(),
                needed: self.len + 1,
            });
        }
        self.buf[self.len] = value;
        self.len += 1;
        Ok(self.len - 1)
    }

    /// Check that `extra` more entries fit.
    pub fn reserve_check(&self, extra: usize) -> Result<()> {
        if self.len + extra > self.buf.len() {
            return Err(Error::CapacityExceeded {
                store: self.store,
                capacity: self.buf.len(),
                needed: self.len + extra,
            });
        }
        Ok(())
    }

    /// Remove all entries (capacity unchanged).
    #[inline]
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// Set the length directly (entries beyond the old length must already be written).
    #[inline]
    pub(crate) fn set_len(&mut self, len: usize) {
        debug_assert!(len <= self.buf.len());
        self.len = len;
    }

    /// The whole buffer including unused slots (scratch use).
    #[inline]
    pub(crate) fn raw_mut(&mut self) -> &mut [T] {
        &mut self.buf
    }

    /// Entries in use.
    #[inline]
    pub fn as_slice(&self) -> &[T] {
        &self.buf[..self.len]
    }

    /// Entries in use, mutable.
    #[inline]
    pub fn as_mut_slice(&mut self) -> &mut [T] {
        &mut self.buf[..self.len]
    }

    /// Entry `i`, or an index error.
    #[inline]
    pub fn get(&self, i: usize) -> Result<&T> {
        self.as_slice().get(i).ok_or(Error::InvalidIndex { store: self.store, index: i })
    }

    /// Entry `i` mutable, or an index error.
    #[inline]
    pub fn get_mut(&mut self, i: usize) -> Result<&mut T> {
        let store = self.store;
        self.as_mut_slice().get_mut(i).ok_or(Error::InvalidIndex { store, index: i })
    }
}

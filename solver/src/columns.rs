//! Per-particle columns, declared once: a structure of arrays whose every column the sort
//! permutes, an inflow release grows, a checkpoint keeps and the memory figure counts, each by
//! the policy written beside it.
//!
//! A set of columns is a struct written through [`particle_columns!`]:
//!
//! ```ignore
//! particle_columns! {
//!     /// The melt's state.
//!     pub struct Melt {
//!         /// Positions, m.
//!         pub pos: Vec3 => Carried,
//!         /// A pass's output, written before it is read every step.
//!         pub rate: Real => Scratch,
//!     }
//! }
//! ```
//!
//! - `Carried`: state between steps. The sort permutes it, a checkpoint keeps it.
//! - `Scratch`: written before it is read in every step. Sized and grown with the set, neither
//!   permuted nor kept.
//!
//! A column is on when it has the set's length and off when it is empty (an optional pass's
//! output in a scene that does not run it): the sort, growth and resizing leave an off column
//! empty. A new field is one line in its set's declaration; nothing else lists the columns.

use crate::math::{Mat3, Real, Vec3};
use crate::neighbors::permute;

/// What happens to a column between steps (see the module's documentation).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Policy {
    /// State between steps: permuted by the sort, kept by a checkpoint.
    Carried,
    /// Written before it is read in every step: only sized.
    Scratch,
}

/// The scratch buffers a permutation goes through, one per element type, kept between sorts
/// so that sorting allocates nothing once they have grown.
#[derive(Clone, Debug, Default)]
pub struct PermuteScratch {
    v: Vec<Vec3>,
    r: Vec<Real>,
    u: Vec<u32>,
    k: Vec<u8>,
    m: Vec<Mat3>,
}

impl PermuteScratch {
    /// Heap memory held, bytes.
    pub fn bytes(&self) -> usize {
        bytes(&self.v) + bytes(&self.r) + bytes(&self.u) + bytes(&self.k) + bytes(&self.m)
    }
}

/// An element type a column may hold.
pub trait Element: Copy + Default + Send + Sync + 'static {
    /// This type's buffer in the permutation scratch.
    fn scratch(s: &mut PermuteScratch) -> &mut Vec<Self>;
}

macro_rules! element {
    ($t:ty, $f:ident) => {
        impl Element for $t {
            fn scratch(s: &mut PermuteScratch) -> &mut Vec<Self> {
                &mut s.$f
            }
        }
    };
}
element!(Vec3, v);
element!(Real, r);
element!(u32, u);
element!(u8, k);
element!(Mat3, m);

/// Heap memory of one column, bytes.
pub fn bytes<T>(v: &Vec<T>) -> usize {
    v.capacity() * std::mem::size_of::<T>()
}

/// Reorders `column` by `perm` if it is carried and on.
pub fn permute_column<T: Element>(
    policy: Policy,
    column: &mut Vec<T>,
    perm: &[u32],
    s: &mut PermuteScratch,
) {
    if policy == Policy::Carried && column.len() == perm.len() {
        permute(column, perm, T::scratch(s));
    }
}

/// Appends a default element to `column` if it is on (has `n` elements).
pub fn grow_column<T: Element>(column: &mut Vec<T>, n: usize) {
    if column.len() == n {
        column.push(T::default());
    }
}

/// Sizes `column` for `n` particles if `on`, empties it otherwise.
pub fn fit_column<T: Element>(column: &mut Vec<T>, n: usize, on: bool) {
    column.resize(if on { n } else { 0 }, T::default());
}

/// What the sort, an inflow release, a resize and the memory figure do to every column of a
/// set. Written by [`particle_columns!`]; callers never list the columns.
pub trait Columns {
    /// Reorders every carried column by `perm` (new index i takes old index `perm[i]`).
    fn permute(&mut self, perm: &[u32], scratch: &mut PermuteScratch);
    /// Appends a default element to every column that is on, for a set of `n` particles
    /// before the append.
    fn grow(&mut self, n: usize);
    /// Heap memory held by the columns, bytes.
    fn bytes(&self) -> usize;
    /// Empties the scratch columns (what a checkpoint leaves out).
    fn drop_scratch(&mut self);
    /// Sizes every column for `n` particles if `on(name)`, and empties it otherwise: after a
    /// checkpoint is read its scratch columns come back this way, the columns of a pass the
    /// scene now runs start from their default, and those of a pass it no longer runs go.
    fn fit(&mut self, n: usize, on: &dyn Fn(&str) -> bool);
    /// Reserves room for `additional` more particles in every column that is on.
    fn reserve(&mut self, additional: usize);
    /// The names of the columns, in declaration order, with their policies.
    #[cfg(test)]
    fn names(&self) -> Vec<(&'static str, Policy)>;
}

/// Declares a set of per-particle columns: the struct, with serde, `Clone`, `Debug` and
/// `Default`, and its [`Columns`] implementation (see the module's documentation).
macro_rules! particle_columns {
    (
        $(#[$attr:meta])*
        $vis:vis struct $name:ident {
            $(
                $(#[doc = $doc:expr])*
                $(#[cfg($cfg:meta)])?
                $fvis:vis $field:ident : $ty:ty => $policy:ident
            ),* $(,)?
        }
    ) => {
        $(#[$attr])*
        #[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
        $vis struct $name {
            $(
                $(#[doc = $doc])*
                $(#[cfg($cfg)])?
                $fvis $field: Vec<$ty>,
            )*
        }

        impl $crate::columns::Columns for $name {
            fn permute(&mut self, perm: &[u32], s: &mut $crate::columns::PermuteScratch) {
                $(
                    $(#[cfg($cfg)])?
                    $crate::columns::permute_column(
                        $crate::columns::Policy::$policy, &mut self.$field, perm, s,
                    );
                )*
            }
            fn grow(&mut self, n: usize) {
                $( $(#[cfg($cfg)])? $crate::columns::grow_column(&mut self.$field, n); )*
            }
            fn bytes(&self) -> usize {
                let mut sum = 0;
                $( $(#[cfg($cfg)])? { sum += $crate::columns::bytes(&self.$field); } )*
                sum
            }
            fn drop_scratch(&mut self) {
                $(
                    $(#[cfg($cfg)])?
                    if $crate::columns::Policy::$policy == $crate::columns::Policy::Scratch {
                        self.$field = Vec::new();
                    }
                )*
            }
            fn fit(&mut self, n: usize, on: &dyn Fn(&str) -> bool) {
                $(
                    $(#[cfg($cfg)])?
                    $crate::columns::fit_column(&mut self.$field, n, on(stringify!($field)));
                )*
            }
            fn reserve(&mut self, additional: usize) {
                $(
                    $(#[cfg($cfg)])?
                    if !self.$field.is_empty() {
                        self.$field.reserve(additional);
                    }
                )*
            }
            #[cfg(test)]
            #[allow(clippy::vec_init_then_push)]
            fn names(&self) -> Vec<(&'static str, $crate::columns::Policy)> {
                let mut names = Vec::new();
                $(
                    $(#[cfg($cfg)])?
                    names.push((stringify!($field), $crate::columns::Policy::$policy));
                )*
                names
            }
        }
    };
}
pub(crate) use particle_columns;

#[cfg(test)]
mod tests {
    use super::*;

    particle_columns! {
        /// A test set.
        struct Set {
            a: Real => Carried,
            b: Vec3 => Scratch,
            c: u32 => Carried,
        }
    }

    #[test]
    fn the_sort_permutes_carried_columns_and_growth_and_fit_follow_each_columns_state() {
        let mut s = Set {
            a: vec![0.0, 1.0, 2.0],
            b: vec![Vec3::new(7.0, 0.0, 0.0); 3],
            c: Vec::new(),
        };
        let mut scratch = PermuteScratch::default();
        s.permute(&[2, 0, 1], &mut scratch);
        assert_eq!(s.a, vec![2.0, 0.0, 1.0]);
        // Scratch is not permuted (it is written before it is read), an off column stays off.
        assert_eq!(s.b[0].x, 7.0);
        assert!(s.c.is_empty());
        s.grow(3);
        assert_eq!((s.a.len(), s.b.len(), s.c.len()), (4, 4, 0));
        s.drop_scratch();
        assert!(s.b.is_empty() && s.a.len() == 4);
        s.fit(4, &|name| name != "c");
        assert_eq!((s.a.len(), s.b.len(), s.c.len()), (4, 4, 0));
        s.fit(4, &|name| name == "c");
        assert_eq!((s.a.len(), s.b.len(), s.c.len()), (0, 0, 4));
        assert_eq!(s.names()[1], ("b", Policy::Scratch));
    }
}

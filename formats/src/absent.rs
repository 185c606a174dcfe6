//! Without `alloc` the owned pack types cannot hold data, but their archived twins (what a
//! reader uses) must be the same. These stand-ins for `String` and `Vec` archive exactly like
//! them and cannot be constructed (they hold [`Infallible`]), so a build without an allocator
//! derives the same `Archived*` types and never serializes.

use core::convert::Infallible;
use core::marker::PhantomData;
use rkyv::string::{ArchivedString, StringResolver};
use rkyv::vec::{ArchivedVec, VecResolver};
use rkyv::{Archive, Place};

/// Archives as [`ArchivedString`]; uninhabited.
pub struct String(Infallible);

impl Archive for String {
    type Archived = ArchivedString;
    type Resolver = StringResolver;

    fn resolve(&self, _: Self::Resolver, _: Place<Self::Archived>) {
        match self.0 {}
    }
}

/// Archives as [`ArchivedVec`]; uninhabited.
pub struct Vec<T>(Infallible, PhantomData<T>);

impl<T: Archive> Archive for Vec<T> {
    type Archived = ArchivedVec<T::Archived>;
    type Resolver = VecResolver;

    fn resolve(&self, _: Self::Resolver, _: Place<Self::Archived>) {
        match self.0 {}
    }
}

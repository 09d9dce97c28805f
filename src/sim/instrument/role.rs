//! Which instrument is which: the named roles the simulator's instruments
//! play, and per-instrument data indexed by them.

/// The part an instrument plays in the scene. Its [`InstrumentRole::index`]
/// is its place in every per-instrument array ([`PerInstrument`]) and in
/// the scene's instrument list; a new instrument is a new role here (and
/// [`INSTRUMENTS`] one larger), not a hunt for `[0]` and `[1]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum InstrumentRole {
    /// The probe, instrument 0: it presses the tissue.
    Probe,
    /// The grasper, instrument 1: its jaws take hold of the tissue.
    Grasper,
}

/// How many instruments the simulator drives (one per [`InstrumentRole`]).
pub const INSTRUMENTS: usize = 2;

/// One value per instrument, in [`InstrumentRole::ALL`] order; index it by
/// role (`poses[InstrumentRole::Grasper]`) or by [`InstrumentRole::index`].
pub type PerInstrument<T> = [T; INSTRUMENTS];

impl InstrumentRole {
    /// Every role, in index order.
    pub const ALL: PerInstrument<InstrumentRole> = [InstrumentRole::Probe, InstrumentRole::Grasper];

    /// The role's place in a [`PerInstrument`] array.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The role's name in the exercise metrics (their JSON keys).
    pub fn name(self) -> &'static str {
        match self {
            InstrumentRole::Probe => "probe",
            InstrumentRole::Grasper => "grasper",
        }
    }
}

impl<T> std::ops::Index<InstrumentRole> for [T; INSTRUMENTS] {
    type Output = T;
    fn index(&self, role: InstrumentRole) -> &T {
        &self[role.index()]
    }
}

impl<T> std::ops::IndexMut<InstrumentRole> for [T; INSTRUMENTS] {
    fn index_mut(&mut self, role: InstrumentRole) -> &mut T {
        &mut self[role.index()]
    }
}

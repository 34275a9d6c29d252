//! The wire format shared by every process, in any language.
//!
//! Every message (request or response) is an iceoryx2 request-response sample made of
//!
//! * a fixed `#[repr(C)]` **user header** ([`RequestHeader`] on requests, [`ResponseHeader`] on
//!   responses), and
//! * a **payload**: a slice of 8-byte words (`[u64]`, iceoryx2 type name `"u64"`), 8-byte aligned.
//!
//! The payload holds up to [`MAX_SECTIONS`] typed *sections*. The header's `sections[slot]`
//! says where section `slot` lies: `offset` in words from the start of the payload and `len` in
//! elements. A section is either
//!
//! * **f64**: `len` IEEE-754 doubles, one per word (bytes `8*offset .. 8*(offset+len)`), or
//! * **u32**: `len` unsigned 32-bit integers packed two per word, consecutive in memory
//!   (element `i` at byte `8*offset + 4*i`), the section padded with zero bytes to a whole
//!   word (it occupies `ceil(len/2)` words).
//!
//! All numbers are in the machine's native byte order (little-endian on x86-64 and aarch64; the
//! peers share memory, so they share a machine). Which slot holds which element type is not on
//! the wire: it is fixed per message `kind` by the protocol of the service (see the users of
//! this crate). Unused slots are `{offset: 0, len: 0}`. Sections may come in any order and
//! must lie inside the payload; [`PayloadReader`] checks this, so a malformed header from a
//! foreign process yields a [`ProtocolError`], never a panic or undefined behaviour.
//!
//! Byte layouts (checked by `tests/layout.rs`):
//!
//! | type | size | align | fields (offset) |
//! |---|---|---|---|
//! | [`Section`] | 8 | 4 | `offset` u32 (0), `len` u32 (4) |
//! | [`RequestHeader`] | 112 | 8 | `version` u32 (0), `kind` u32 (4), `sequence` u64 (8), `scalars` [f64; 4] (16), `sections` [Section; 8] (48) |
//! | [`ResponseHeader`] | 376 | 8 | `version` u32 (0), `kind` u32 (4), `sequence` u64 (8), `status` u32 (16), `flags` u32 (20), `scalars` [f64; 4] (24), `sections` [Section; 8] (56), `message_len` u32 (120), `message` [u8; 252] (124) |
//!
//! iceoryx2 type names: request header `"lfc::RequestHeader"`, response header
//! `"lfc::ResponseHeader"`, payload element `"u64"` on both directions.

use iceoryx2::prelude::ZeroCopySend;

/// Version of this wire format, carried in every header's `version` field.
pub const PROTOCOL_VERSION: u32 = 1;

/// Number of section slots in every header.
pub const MAX_SECTIONS: usize = 8;

/// Size of the UTF-8 error/info text buffer in [`ResponseHeader::message`].
pub const MESSAGE_CAPACITY: usize = 252;

/// Where one typed section lies in the payload.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, ZeroCopySend)]
#[type_name("lfc::Section")]
#[repr(C)]
pub struct Section {
    /// Start of the section in 8-byte words from the start of the payload.
    pub offset: u32,
    /// Number of elements (not words) in the section.
    pub len: u32,
}

/// User header of every request (112 bytes, 8-aligned).
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("lfc::RequestHeader")]
#[repr(C)]
pub struct RequestHeader {
    /// Wire format version, [`PROTOCOL_VERSION`].
    pub version: u32,
    /// Message kind, one of [`RequestKind`].
    pub kind: u32,
    /// Sequence number chosen by the client; echoed in the response.
    pub sequence: u64,
    /// Up to four scalar arguments; their meaning is fixed per kind.
    pub scalars: [f64; 4],
    /// The payload's sections, by slot.
    pub sections: [Section; MAX_SECTIONS],
}

impl RequestHeader {
    /// The request's kind, if its `kind` names one.
    pub fn request_kind(&self) -> Result<RequestKind, UnknownCode> {
        RequestKind::try_from(self.kind)
    }

    /// A header of the current [`PROTOCOL_VERSION`].
    pub fn new(
        kind: impl WireKind,
        sequence: u64,
        scalars: [f64; 4],
        sections: [Section; MAX_SECTIONS],
    ) -> Self {
        Self {
            version: PROTOCOL_VERSION,
            kind: kind.wire(),
            sequence,
            scalars,
            sections,
        }
    }
}

/// User header of every response (376 bytes, 8-aligned).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("lfc::ResponseHeader")]
#[repr(C)]
pub struct ResponseHeader {
    /// Wire format version, [`PROTOCOL_VERSION`].
    pub version: u32,
    /// Kind of the request this answers.
    pub kind: u32,
    /// Sequence number of the request this answers.
    pub sequence: u64,
    /// [`ErrorCode::Ok`] (0) on success, else an [`ErrorCode`].
    pub status: u32,
    /// Kind-specific flags.
    pub flags: u32,
    /// Up to four scalar results; their meaning is fixed per kind.
    pub scalars: [f64; 4],
    /// The payload's sections, by slot.
    pub sections: [Section; MAX_SECTIONS],
    /// Number of valid bytes in `message`.
    pub message_len: u32,
    /// UTF-8 text: the error message when `status != 0`, or information (HELLO).
    pub message: [u8; MESSAGE_CAPACITY],
}

impl Default for ResponseHeader {
    fn default() -> Self {
        Self {
            version: PROTOCOL_VERSION,
            kind: 0,
            sequence: 0,
            status: ErrorCode::Ok.code(),
            flags: 0,
            scalars: [0.0; 4],
            sections: [Section::default(); MAX_SECTIONS],
            message_len: 0,
            message: [0; MESSAGE_CAPACITY],
        }
    }
}

impl ResponseHeader {
    /// The message text; invalid UTF-8 is replaced and `message_len` is clamped to the buffer.
    pub fn message(&self) -> String {
        let n = (self.message_len as usize).min(MESSAGE_CAPACITY);
        String::from_utf8_lossy(&self.message[..n]).into_owned()
    }

    /// Stores `text`, truncated at a character boundary to [`MESSAGE_CAPACITY`] bytes; the rest
    /// of the buffer is zeroed.
    pub fn set_message(&mut self, text: &str) {
        let mut n = text.len().min(MESSAGE_CAPACITY);
        while !text.is_char_boundary(n) {
            n -= 1;
        }
        self.message = [0; MESSAGE_CAPACITY];
        self.message[..n].copy_from_slice(&text.as_bytes()[..n]);
        self.message_len = n as u32;
    }
}

/// Request kinds (the `kind` field of [`RequestHeader`] and [`ResponseHeader`]; on the wire
/// the `u32` of [`RequestKind::code`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum RequestKind {
    /// Ping; the server answers with its role and version in the message text.
    Hello = 1,
    /// Planner: compute a path.
    Plan = 10,
    /// Planner: features of a path.
    Features = 11,
    /// Planner: plan a set of tasks under each of a set of weight vectors.
    PlanBatch = 12,
    /// Learner: weight update.
    Update = 20,
    /// Learner: reset its state.
    Reset = 21,
    /// Learner: weight vectors drawn from the set consistent with the corrections.
    Sample = 22,
    /// User: correct a path.
    Correct = 30,
    /// User: score a path.
    Score = 31,
    /// Any server: answer and stop serving.
    Shutdown = 99,
}

impl RequestKind {
    /// Every kind, in the order of their codes.
    pub const ALL: [RequestKind; 10] = [
        RequestKind::Hello,
        RequestKind::Plan,
        RequestKind::Features,
        RequestKind::PlanBatch,
        RequestKind::Update,
        RequestKind::Reset,
        RequestKind::Sample,
        RequestKind::Correct,
        RequestKind::Score,
        RequestKind::Shutdown,
    ];

    /// The kind's code on the wire.
    pub const fn code(self) -> u32 {
        self as u32
    }

    /// The kind's name, as the protocol document writes it (`PLAN_BATCH`).
    pub const fn name(self) -> &'static str {
        match self {
            RequestKind::Hello => "HELLO",
            RequestKind::Plan => "PLAN",
            RequestKind::Features => "FEATURES",
            RequestKind::PlanBatch => "PLAN_BATCH",
            RequestKind::Update => "UPDATE",
            RequestKind::Reset => "RESET",
            RequestKind::Sample => "SAMPLE",
            RequestKind::Correct => "CORRECT",
            RequestKind::Score => "SCORE",
            RequestKind::Shutdown => "SHUTDOWN",
        }
    }

    /// The name of a code read from the wire, for messages (`"UNKNOWN"` for no kind).
    pub fn name_of(code: u32) -> &'static str {
        RequestKind::try_from(code).map_or("UNKNOWN", RequestKind::name)
    }
}

impl TryFrom<u32> for RequestKind {
    type Error = UnknownCode;
    fn try_from(code: u32) -> Result<Self, UnknownCode> {
        RequestKind::ALL
            .into_iter()
            .find(|k| k.code() == code)
            .ok_or(UnknownCode(code))
    }
}

impl From<RequestKind> for u32 {
    fn from(kind: RequestKind) -> u32 {
        kind.code()
    }
}

impl std::fmt::Display for RequestKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

/// What a request's `kind` field can be written from: a [`RequestKind`], or a raw `u32` (what a
/// foreign peer may send, and what tests send to see it refused).
pub trait WireKind {
    /// The value of the `kind` field.
    fn wire(self) -> u32;
}

impl WireKind for RequestKind {
    fn wire(self) -> u32 {
        self.code()
    }
}

impl WireKind for u32 {
    fn wire(self) -> u32 {
        self
    }
}

/// A `kind` read from the wire is the kind of this code.
impl PartialEq<RequestKind> for u32 {
    fn eq(&self, kind: &RequestKind) -> bool {
        *self == kind.code()
    }
}

/// A `u32` from the wire that names no [`RequestKind`] or [`ErrorCode`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("unknown code {0}")]
pub struct UnknownCode(pub u32);

/// Status codes (the response `status` field; on the wire the `u32` of [`ErrorCode::code`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum ErrorCode {
    /// Success.
    Ok = 0,
    /// The request's `version` is not [`PROTOCOL_VERSION`].
    BadVersion = 1,
    /// The server does not know the request kind.
    UnknownKind = 2,
    /// Wrong lengths or sections.
    Malformed = 3,
    /// An index or id out of range.
    OutOfRange = 4,
    /// A value is invalid (NaN, negative where not allowed, ...).
    InvalidValue = 5,
    /// The problem has no solution (no path, infeasible QP, ...).
    Infeasible = 6,
    /// The computation failed.
    Failed = 7,
    /// The request is understood but not supported by this server.
    Unsupported = 8,
    /// The user gave no answer within its time limit (a person who took longer than the web
    /// user's `--answer-timeout`): the path is skipped and the run goes on.
    NoAnswer = 9,
}

impl ErrorCode {
    /// Every code, in order.
    pub const ALL: [ErrorCode; 10] = [
        ErrorCode::Ok,
        ErrorCode::BadVersion,
        ErrorCode::UnknownKind,
        ErrorCode::Malformed,
        ErrorCode::OutOfRange,
        ErrorCode::InvalidValue,
        ErrorCode::Infeasible,
        ErrorCode::Failed,
        ErrorCode::Unsupported,
        ErrorCode::NoAnswer,
    ];

    /// The code on the wire.
    pub const fn code(self) -> u32 {
        self as u32
    }

    /// The code's name, as the protocol document writes it (`OUT_OF_RANGE`).
    pub const fn name(self) -> &'static str {
        match self {
            ErrorCode::Ok => "OK",
            ErrorCode::BadVersion => "BAD_VERSION",
            ErrorCode::UnknownKind => "UNKNOWN_KIND",
            ErrorCode::Malformed => "MALFORMED",
            ErrorCode::OutOfRange => "OUT_OF_RANGE",
            ErrorCode::InvalidValue => "INVALID_VALUE",
            ErrorCode::Infeasible => "INFEASIBLE",
            ErrorCode::Failed => "FAILED",
            ErrorCode::Unsupported => "UNSUPPORTED",
            ErrorCode::NoAnswer => "NO_ANSWER",
        }
    }

    /// The name of a status read from the wire, for messages (`"UNKNOWN_CODE"` for no code).
    pub fn name_of(code: u32) -> &'static str {
        ErrorCode::try_from(code).map_or("UNKNOWN_CODE", ErrorCode::name)
    }
}

impl TryFrom<u32> for ErrorCode {
    type Error = UnknownCode;
    fn try_from(code: u32) -> Result<Self, UnknownCode> {
        ErrorCode::ALL
            .into_iter()
            .find(|c| c.code() == code)
            .ok_or(UnknownCode(code))
    }
}

impl From<ErrorCode> for u32 {
    fn from(code: ErrorCode) -> u32 {
        code.code()
    }
}

/// A `status` read from the wire is this code.
impl PartialEq<ErrorCode> for u32 {
    fn eq(&self, code: &ErrorCode) -> bool {
        *self == code.code()
    }
}

impl std::fmt::Display for ErrorCode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

/// Element type of a section (a Rust-side description; not on the wire).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SectionType {
    /// IEEE-754 doubles, one per word.
    F64,
    /// Unsigned 32-bit integers, two per word.
    U32,
}

impl SectionType {
    /// Number of payload words `len` elements of this type occupy.
    pub fn words(self, len: u64) -> u64 {
        match self {
            SectionType::F64 => len,
            SectionType::U32 => len.div_ceil(2),
        }
    }
}

impl std::fmt::Display for SectionType {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            SectionType::F64 => "f64",
            SectionType::U32 => "u32",
        })
    }
}

/// Errors of the wire format: malformed headers, bad slots, wrong lengths.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ProtocolError {
    /// A slot number is not below [`MAX_SECTIONS`].
    #[error("section slot {slot} does not exist (slots are 0..{MAX_SECTIONS})")]
    BadSlot {
        /// The slot asked for.
        slot: usize,
    },
    /// A slot was declared twice in a [`Layout`].
    #[error("section slot {slot} is declared twice")]
    DuplicateSlot {
        /// The slot.
        slot: usize,
    },
    /// A slot is not declared in the [`Layout`], or declared with another type.
    #[error("section slot {slot} is {actual}, not {expected}")]
    WrongType {
        /// The slot.
        slot: usize,
        /// The type asked for.
        expected: SectionType,
        /// What the layout declares ("absent" if not declared).
        actual: &'static str,
    },
    /// A section does not lie inside the payload.
    #[error(
        "section {slot} (offset {offset} words, {len} {ty} elements) exceeds the payload of {payload_words} words"
    )]
    OutOfBounds {
        /// The slot.
        slot: usize,
        /// Its offset in words.
        offset: u32,
        /// Its length in elements.
        len: u32,
        /// The element type it was read as.
        ty: SectionType,
        /// The payload length in words.
        payload_words: usize,
    },
    /// A section has a length other than required.
    #[error("section {slot} has {got} elements, expected {expected}")]
    LengthMismatch {
        /// The slot.
        slot: usize,
        /// Required length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
    /// A layout is too large for the 32-bit offsets and lengths of the wire format.
    #[error("payload too large: {what}")]
    TooLarge {
        /// What overflowed.
        what: String,
    },
    /// A response does not match its request (kind or sequence number).
    #[error("unexpected message: {what}")]
    Unexpected {
        /// What did not match.
        what: String,
    },
    /// The header's version is not [`PROTOCOL_VERSION`].
    #[error("protocol version {got}, expected {PROTOCOL_VERSION}")]
    BadVersion {
        /// The version received.
        got: u32,
    },
}

impl ProtocolError {
    /// The [`ErrorCode`] this error is reported with in a response.
    pub fn code(&self) -> ErrorCode {
        match self {
            ProtocolError::BadVersion { .. } => ErrorCode::BadVersion,
            _ => ErrorCode::Malformed,
        }
    }
}

/// Describes which slots a payload has, of which type and length, and computes their offsets.
///
/// Sections are placed in the order they are added, each at a word boundary.
///
/// ```
/// use lfc_shared::Layout;
/// let layout = Layout::new().f64(0, 3).u32(1, 5);
/// assert_eq!(layout.total_words(), 3 + 3);
/// assert_eq!(layout.sections()[1].offset, 3);
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Layout {
    types: [Option<SectionType>; MAX_SECTIONS],
    sections: [Section; MAX_SECTIONS],
    total_words: u32,
}

impl Layout {
    /// An empty layout (no sections, zero words).
    pub fn new() -> Self {
        Self::default()
    }

    /// Builds a layout from `(slot, type, len)` entries, in this order.
    pub fn from_entries(entries: &[(usize, SectionType, usize)]) -> Result<Self, ProtocolError> {
        let mut layout = Self::new();
        for &(slot, ty, len) in entries {
            layout = layout.try_add(slot, ty, len)?;
        }
        Ok(layout)
    }

    /// Adds a section of `len` elements of type `ty` in `slot`, after the sections added so far.
    pub fn try_add(
        mut self,
        slot: usize,
        ty: SectionType,
        len: usize,
    ) -> Result<Self, ProtocolError> {
        if slot >= MAX_SECTIONS {
            return Err(ProtocolError::BadSlot { slot });
        }
        if self.types[slot].is_some() {
            return Err(ProtocolError::DuplicateSlot { slot });
        }
        let len32 = u32::try_from(len).map_err(|_| ProtocolError::TooLarge {
            what: format!("section {slot} has {len} elements (max {})", u32::MAX),
        })?;
        let words = ty.words(len as u64);
        let end = u64::from(self.total_words) + words;
        let end32 = u32::try_from(end).map_err(|_| ProtocolError::TooLarge {
            what: format!("payload of {end} words (max {})", u32::MAX),
        })?;
        self.types[slot] = Some(ty);
        self.sections[slot] = Section {
            offset: self.total_words,
            len: len32,
        };
        self.total_words = end32;
        Ok(self)
    }

    /// Adds an f64 section; see [`Layout::try_add`].
    ///
    /// # Panics
    /// If `slot >= MAX_SECTIONS`, the slot is already used, or the payload exceeds 2³² words.
    pub fn f64(self, slot: usize, len: usize) -> Self {
        match self.try_add(slot, SectionType::F64, len) {
            Ok(v) => v,
            Err(e) => panic!("Layout::f64: {e}"),
        }
    }

    /// Adds a u32 section; see [`Layout::try_add`].
    ///
    /// # Panics
    /// If `slot >= MAX_SECTIONS`, the slot is already used, or the payload exceeds 2³² words.
    pub fn u32(self, slot: usize, len: usize) -> Self {
        match self.try_add(slot, SectionType::U32, len) {
            Ok(v) => v,
            Err(e) => panic!("Layout::u32: {e}"),
        }
    }

    /// The section table to put in a header.
    pub fn sections(&self) -> [Section; MAX_SECTIONS] {
        self.sections
    }

    /// Total payload length in words.
    pub fn total_words(&self) -> usize {
        self.total_words as usize
    }

    /// The type of a slot, `None` if the slot is unused or out of range.
    pub fn slot_type(&self, slot: usize) -> Option<SectionType> {
        self.types.get(slot).copied().flatten()
    }

    /// The length in elements of a slot (0 if unused or out of range).
    pub fn len(&self, slot: usize) -> usize {
        self.sections.get(slot).map_or(0, |s| s.len as usize)
    }

    /// True if no section is declared.
    pub fn is_empty(&self) -> bool {
        self.types.iter().all(Option::is_none)
    }

    fn check(&self, slot: usize, ty: SectionType) -> Result<Section, ProtocolError> {
        match self.slot_type(slot) {
            Some(t) if t == ty => Ok(self.sections[slot]),
            Some(SectionType::F64) => Err(ProtocolError::WrongType {
                slot,
                expected: ty,
                actual: "f64",
            }),
            Some(SectionType::U32) => Err(ProtocolError::WrongType {
                slot,
                expected: ty,
                actual: "u32",
            }),
            None if slot >= MAX_SECTIONS => Err(ProtocolError::BadSlot { slot }),
            None => Err(ProtocolError::WrongType {
                slot,
                expected: ty,
                actual: "absent",
            }),
        }
    }
}

/// Writes typed sections into a payload of words laid out by a [`Layout`].
///
/// The element type of each slot is the one declared in the layout: asking for another one is
/// a programming error of the writer ([`PayloadWriter::f64_mut`] panics,
/// [`PayloadWriter::try_f64_mut`] returns an error).
#[derive(Debug)]
pub struct PayloadWriter<'a> {
    words: &'a mut [u64],
    layout: Layout,
}

impl<'a> PayloadWriter<'a> {
    /// A writer over `words`, which must be at least `layout.total_words()` long. The padding
    /// half-word of every odd-length u32 section is zeroed.
    pub fn new(words: &'a mut [u64], layout: &Layout) -> Result<Self, ProtocolError> {
        if words.len() < layout.total_words() {
            return Err(ProtocolError::TooLarge {
                what: format!(
                    "layout needs {} words, payload has {}",
                    layout.total_words(),
                    words.len()
                ),
            });
        }
        for slot in 0..MAX_SECTIONS {
            if layout.slot_type(slot) == Some(SectionType::U32) {
                let s = layout.sections[slot];
                if s.len % 2 == 1 {
                    let last = s.offset as usize + (s.len as usize) / 2;
                    words[last] = 0;
                }
            }
        }
        Ok(Self {
            words,
            layout: *layout,
        })
    }

    /// The layout this writer follows.
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// The f64 section in `slot`, or an error if the layout does not declare `slot` as f64.
    pub fn try_f64_mut(&mut self, slot: usize) -> Result<&mut [f64], ProtocolError> {
        let s = self.layout.check(slot, SectionType::F64)?;
        let start = s.offset as usize;
        let words = &mut self.words[start..start + s.len as usize];
        Ok(bytemuck::cast_slice_mut(words))
    }

    /// The u32 section in `slot`, or an error if the layout does not declare `slot` as u32.
    pub fn try_u32_mut(&mut self, slot: usize) -> Result<&mut [u32], ProtocolError> {
        let s = self.layout.check(slot, SectionType::U32)?;
        let start = s.offset as usize;
        let nwords = (s.len as usize).div_ceil(2);
        let words = &mut self.words[start..start + nwords];
        let all: &mut [u32] = bytemuck::cast_slice_mut(words);
        Ok(&mut all[..s.len as usize])
    }

    /// The f64 section in `slot`.
    ///
    /// # Panics
    /// If the layout does not declare `slot` as an f64 section (a bug of the writer).
    pub fn f64_mut(&mut self, slot: usize) -> &mut [f64] {
        match self.try_f64_mut(slot) {
            Ok(v) => v,
            Err(e) => panic!("PayloadWriter::f64_mut: {e}"),
        }
    }

    /// The u32 section in `slot`.
    ///
    /// # Panics
    /// If the layout does not declare `slot` as a u32 section (a bug of the writer).
    pub fn u32_mut(&mut self, slot: usize) -> &mut [u32] {
        match self.try_u32_mut(slot) {
            Ok(v) => v,
            Err(e) => panic!("PayloadWriter::u32_mut: {e}"),
        }
    }
}

/// Reads typed sections from a received payload, validating every access.
///
/// The section table is copied (a peer cannot change it after validation). Any bit pattern is
/// a valid `f64` or `u32`, so reading a slot as the wrong type yields wrong values (or an
/// out-of-bounds error), never undefined behaviour; the type of each slot is fixed by the
/// protocol of the message kind.
#[derive(Debug, Clone, Copy)]
pub struct PayloadReader<'a> {
    words: &'a [u64],
    sections: [Section; MAX_SECTIONS],
}

impl<'a> PayloadReader<'a> {
    /// A reader over `words` with the section table of a header. Fails if any section cannot
    /// lie inside the payload even as u32 (`offset + ceil(len/2) > words.len()`).
    pub fn new(
        words: &'a [u64],
        sections: &[Section; MAX_SECTIONS],
    ) -> Result<Self, ProtocolError> {
        let sections = *sections;
        for (slot, s) in sections.iter().enumerate() {
            Self::bounds(words.len(), slot, *s, SectionType::U32)?;
        }
        Ok(Self { words, sections })
    }

    /// An empty payload with no sections.
    pub fn empty() -> PayloadReader<'static> {
        PayloadReader {
            words: &[],
            sections: [Section::default(); MAX_SECTIONS],
        }
    }

    fn bounds(
        payload_words: usize,
        slot: usize,
        s: Section,
        ty: SectionType,
    ) -> Result<(usize, usize), ProtocolError> {
        let start = u64::from(s.offset);
        let end = start + ty.words(u64::from(s.len));
        if end > payload_words as u64 {
            return Err(ProtocolError::OutOfBounds {
                slot,
                offset: s.offset,
                len: s.len,
                ty,
                payload_words,
            });
        }
        Ok((start as usize, end as usize))
    }

    fn section(&self, slot: usize) -> Result<Section, ProtocolError> {
        self.sections
            .get(slot)
            .copied()
            .ok_or(ProtocolError::BadSlot { slot })
    }

    /// The whole payload in words.
    pub fn words(&self) -> &'a [u64] {
        self.words
    }

    /// The (copied, validated) section table.
    pub fn sections(&self) -> &[Section; MAX_SECTIONS] {
        &self.sections
    }

    /// Length in elements of a slot as the header says (0 for an out-of-range slot).
    pub fn len(&self, slot: usize) -> usize {
        self.sections.get(slot).map_or(0, |s| s.len as usize)
    }

    /// True if the payload has no words.
    pub fn is_empty(&self) -> bool {
        self.words.is_empty()
    }

    /// Slot `slot` read as f64 elements.
    pub fn f64(&self, slot: usize) -> Result<&'a [f64], ProtocolError> {
        let s = self.section(slot)?;
        let (a, b) = Self::bounds(self.words.len(), slot, s, SectionType::F64)?;
        Ok(bytemuck::cast_slice(&self.words[a..b]))
    }

    /// Slot `slot` read as u32 elements.
    pub fn u32(&self, slot: usize) -> Result<&'a [u32], ProtocolError> {
        let s = self.section(slot)?;
        let (a, b) = Self::bounds(self.words.len(), slot, s, SectionType::U32)?;
        let all: &'a [u32] = bytemuck::cast_slice(&self.words[a..b]);
        Ok(&all[..s.len as usize])
    }

    /// Slot `slot` as f64, required to have exactly `len` elements.
    pub fn f64_exact(&self, slot: usize, len: usize) -> Result<&'a [f64], ProtocolError> {
        let v = self.f64(slot)?;
        if v.len() != len {
            return Err(ProtocolError::LengthMismatch {
                slot,
                expected: len,
                got: v.len(),
            });
        }
        Ok(v)
    }

    /// Slot `slot` as u32, required to have exactly `len` elements.
    pub fn u32_exact(&self, slot: usize, len: usize) -> Result<&'a [u32], ProtocolError> {
        let v = self.u32(slot)?;
        if v.len() != len {
            return Err(ProtocolError::LengthMismatch {
                slot,
                expected: len,
                got: v.len(),
            });
        }
        Ok(v)
    }
}

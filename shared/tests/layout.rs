//! Byte layouts of the wire types and the safety of the payload accessors.

use std::mem::{align_of, offset_of, size_of};

use lfc_shared::*;

#[test]
fn section_layout() {
    assert_eq!(size_of::<Section>(), 8);
    assert_eq!(align_of::<Section>(), 4);
    assert_eq!(offset_of!(Section, offset), 0);
    assert_eq!(offset_of!(Section, len), 4);
}

#[test]
fn request_header_layout() {
    assert_eq!(size_of::<RequestHeader>(), 112);
    assert_eq!(align_of::<RequestHeader>(), 8);
    assert_eq!(offset_of!(RequestHeader, version), 0);
    assert_eq!(offset_of!(RequestHeader, kind), 4);
    assert_eq!(offset_of!(RequestHeader, sequence), 8);
    assert_eq!(offset_of!(RequestHeader, scalars), 16);
    assert_eq!(offset_of!(RequestHeader, sections), 48);
    assert_eq!(size_of::<RequestHeader>() % 8, 0);
}

#[test]
fn response_header_layout() {
    assert_eq!(size_of::<ResponseHeader>(), 376);
    assert_eq!(align_of::<ResponseHeader>(), 8);
    assert_eq!(offset_of!(ResponseHeader, version), 0);
    assert_eq!(offset_of!(ResponseHeader, kind), 4);
    assert_eq!(offset_of!(ResponseHeader, sequence), 8);
    assert_eq!(offset_of!(ResponseHeader, status), 16);
    assert_eq!(offset_of!(ResponseHeader, flags), 20);
    assert_eq!(offset_of!(ResponseHeader, scalars), 24);
    assert_eq!(offset_of!(ResponseHeader, sections), 56);
    assert_eq!(offset_of!(ResponseHeader, message_len), 120);
    assert_eq!(offset_of!(ResponseHeader, message), 124);
    assert_eq!(size_of::<ResponseHeader>() % 8, 0);
}

#[test]
fn type_names_are_stable() {
    use iceoryx2::prelude::ZeroCopySend;
    unsafe {
        assert_eq!(RequestHeader::type_name(), "lfc::RequestHeader");
        assert_eq!(ResponseHeader::type_name(), "lfc::ResponseHeader");
        assert_eq!(Section::type_name(), "lfc::Section");
    }
}

#[test]
fn layout_offsets_and_padding() {
    let layout = Layout::new().u32(2, 3).f64(0, 4).u32(5, 0).f64(7, 1);
    let s = layout.sections();
    assert_eq!(s[2], Section { offset: 0, len: 3 });
    assert_eq!(s[0], Section { offset: 2, len: 4 });
    assert_eq!(s[5], Section { offset: 6, len: 0 });
    assert_eq!(s[7], Section { offset: 6, len: 1 });
    assert_eq!(s[1], Section::default());
    assert_eq!(layout.total_words(), 7);

    let mut words = vec![u64::MAX; layout.total_words()];
    {
        let mut w = PayloadWriter::new(&mut words, &layout).unwrap();
        w.u32_mut(2).copy_from_slice(&[1, 2, 3]);
        w.f64_mut(0).copy_from_slice(&[0.5, -1.0, 2.0, 1e300]);
        w.f64_mut(7)[0] = 7.0;
        assert!(w.u32_mut(5).is_empty());
    }
    // u32 elements packed two per word, native order, the padding zeroed.
    assert_eq!(bytemuck_u32(&words[0..2]), vec![1, 2, 3, 0]);
    let r = PayloadReader::new(&words, &layout.sections()).unwrap();
    assert_eq!(r.u32(2).unwrap(), &[1, 2, 3]);
    assert_eq!(r.f64(0).unwrap(), &[0.5, -1.0, 2.0, 1e300]);
    assert_eq!(r.f64(7).unwrap(), &[7.0]);
    assert_eq!(r.f64_exact(0, 4).unwrap().len(), 4);
    assert!(matches!(
        r.f64_exact(0, 5),
        Err(ProtocolError::LengthMismatch {
            slot: 0,
            expected: 5,
            got: 4
        })
    ));
    assert_eq!(r.u32(1).unwrap(), &[] as &[u32]);
}

fn bytemuck_u32(words: &[u64]) -> Vec<u32> {
    words
        .iter()
        .flat_map(|w| {
            let b = w.to_ne_bytes();
            [
                u32::from_ne_bytes([b[0], b[1], b[2], b[3]]),
                u32::from_ne_bytes([b[4], b[5], b[6], b[7]]),
            ]
        })
        .collect()
}

#[test]
fn layout_rejects_bad_slots() {
    assert!(matches!(
        Layout::new().try_add(8, SectionType::F64, 1),
        Err(ProtocolError::BadSlot { slot: 8 })
    ));
    assert!(matches!(
        Layout::new().f64(1, 1).try_add(1, SectionType::U32, 1),
        Err(ProtocolError::DuplicateSlot { slot: 1 })
    ));
    assert!(matches!(
        Layout::new()
            .f64(0, u32::MAX as usize)
            .try_add(1, SectionType::F64, 1),
        Err(ProtocolError::TooLarge { .. })
    ));
    assert!(matches!(
        Layout::new().try_add(0, SectionType::U32, u32::MAX as usize + 1),
        Err(ProtocolError::TooLarge { .. })
    ));
    let l = Layout::from_entries(&[(0, SectionType::F64, 2), (3, SectionType::U32, 2)]).unwrap();
    assert_eq!(l.total_words(), 3);
}

#[test]
fn writer_rejects_wrong_types() {
    let layout = Layout::new().f64(0, 2).u32(1, 2);
    let mut words = vec![0u64; layout.total_words()];
    let mut w = PayloadWriter::new(&mut words, &layout).unwrap();
    assert!(matches!(
        w.try_u32_mut(0),
        Err(ProtocolError::WrongType {
            slot: 0,
            expected: SectionType::U32,
            actual: "f64"
        })
    ));
    assert!(matches!(
        w.try_f64_mut(1),
        Err(ProtocolError::WrongType {
            slot: 1,
            expected: SectionType::F64,
            actual: "u32"
        })
    ));
    assert!(matches!(
        w.try_f64_mut(2),
        Err(ProtocolError::WrongType {
            actual: "absent",
            ..
        })
    ));
    assert!(matches!(
        w.try_f64_mut(9),
        Err(ProtocolError::BadSlot { slot: 9 })
    ));
    let wrong = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let mut words = vec![0u64; 3];
        let mut w = PayloadWriter::new(&mut words, &layout).unwrap();
        w.f64_mut(1).len()
    }));
    assert!(wrong.is_err(), "f64_mut on a u32 slot must panic");
    // A payload shorter than the layout is refused.
    let mut short = vec![0u64; 2];
    assert!(PayloadWriter::new(&mut short, &layout).is_err());
}

#[test]
fn reader_rejects_out_of_bounds() {
    let words = vec![0u64; 4];
    let mut sections = [Section::default(); MAX_SECTIONS];
    // Exactly fits as f64.
    sections[0] = Section { offset: 0, len: 4 };
    assert!(PayloadReader::new(&words, &sections).is_ok());
    // One element past the end (even as u32: 5 words needed for 9 u32).
    sections[0] = Section { offset: 0, len: 9 };
    assert!(matches!(
        PayloadReader::new(&words, &sections),
        Err(ProtocolError::OutOfBounds { slot: 0, .. })
    ));
    // Fits as u32 (8 u32 = 4 words) but not as f64: the f64 access is refused.
    sections[0] = Section { offset: 0, len: 8 };
    let r = PayloadReader::new(&words, &sections).unwrap();
    assert_eq!(r.u32(0).unwrap().len(), 8);
    assert!(matches!(
        r.f64(0),
        Err(ProtocolError::OutOfBounds { slot: 0, .. })
    ));
    // Offset past the end in another slot.
    sections[0] = Section::default();
    sections[6] = Section { offset: 5, len: 0 };
    assert!(matches!(
        PayloadReader::new(&words, &sections),
        Err(ProtocolError::OutOfBounds { slot: 6, .. })
    ));
}

#[test]
fn reader_rejects_offset_overflow() {
    let words = vec![0u64; 4];
    let mut sections = [Section::default(); MAX_SECTIONS];
    sections[3] = Section {
        offset: u32::MAX,
        len: u32::MAX,
    };
    assert!(matches!(
        PayloadReader::new(&words, &sections),
        Err(ProtocolError::OutOfBounds { slot: 3, .. })
    ));
    sections[3] = Section {
        offset: u32::MAX - 1,
        len: 4,
    };
    assert!(PayloadReader::new(&words, &sections).is_err());
    // Empty payload, non-empty section.
    let mut sections = [Section::default(); MAX_SECTIONS];
    sections[0] = Section { offset: 0, len: 1 };
    assert!(PayloadReader::new(&[], &sections).is_err());
    let r = PayloadReader::new(&words, &[Section::default(); MAX_SECTIONS]).unwrap();
    assert!(matches!(r.f64(8), Err(ProtocolError::BadSlot { slot: 8 })));
    assert!(matches!(
        r.u32(100),
        Err(ProtocolError::BadSlot { slot: 100 })
    ));
}

#[test]
fn message_text_roundtrip_and_truncation() {
    let mut h = ResponseHeader::default();
    h.set_message("héllo");
    assert_eq!(h.message(), "héllo");
    let long = "é".repeat(200); // 400 bytes
    h.set_message(&long);
    assert!(h.message_len as usize <= MESSAGE_CAPACITY);
    assert_eq!(h.message(), "é".repeat(126));
    // A foreign process may send a too-long length or invalid UTF-8: no panic.
    h.message_len = 10_000;
    h.message[0] = 0xff;
    let _ = h.message();
    assert_eq!(ErrorCode::Malformed.name(), "MALFORMED");
    assert_eq!(RequestKind::Plan.name(), "PLAN");
}

/// The position of every kind and code in `ALL`, by an exhaustive match: a variant added without
/// its place in `ALL` fails to compile here or fails the test.
fn kind_index(k: RequestKind) -> usize {
    match k {
        RequestKind::Hello => 0,
        RequestKind::Plan => 1,
        RequestKind::Features => 2,
        RequestKind::PlanBatch => 3,
        RequestKind::Update => 4,
        RequestKind::Reset => 5,
        RequestKind::Sample => 6,
        RequestKind::Correct => 7,
        RequestKind::Score => 8,
        RequestKind::Shutdown => 9,
    }
}

fn code_index(c: ErrorCode) -> usize {
    match c {
        ErrorCode::Ok => 0,
        ErrorCode::BadVersion => 1,
        ErrorCode::UnknownKind => 2,
        ErrorCode::Malformed => 3,
        ErrorCode::OutOfRange => 4,
        ErrorCode::InvalidValue => 5,
        ErrorCode::Infeasible => 6,
        ErrorCode::Failed => 7,
        ErrorCode::Unsupported => 8,
        ErrorCode::NoAnswer => 9,
    }
}

#[test]
fn kinds_and_codes_round_trip_through_their_wire_values() {
    for (i, kind) in RequestKind::ALL.into_iter().enumerate() {
        assert_eq!(kind_index(kind), i, "{kind} at its place in ALL");
    }
    assert_eq!(
        RequestKind::ALL.len(),
        kind_index(RequestKind::Shutdown) + 1
    );
    for (i, code) in ErrorCode::ALL.into_iter().enumerate() {
        assert_eq!(code_index(code), i, "{code} at its place in ALL");
    }
    assert_eq!(ErrorCode::ALL.len(), code_index(ErrorCode::NoAnswer) + 1);
    for kind in RequestKind::ALL {
        assert_eq!(RequestKind::try_from(kind.code()), Ok(kind));
        assert_eq!(RequestKind::name_of(kind.code()), kind.name());
    }
    for code in ErrorCode::ALL {
        assert_eq!(ErrorCode::try_from(code.code()), Ok(code));
        assert_eq!(ErrorCode::name_of(code.code()), code.name());
    }
    // the values the protocol document gives
    assert_eq!(
        (RequestKind::PlanBatch.code(), RequestKind::Shutdown.code()),
        (12, 99)
    );
    assert_eq!(
        (
            ErrorCode::Ok.code(),
            ErrorCode::Unsupported.code(),
            ErrorCode::NoAnswer.code()
        ),
        (0, 8, 9)
    );
    // a value from the wire that names nothing
    assert_eq!(RequestKind::try_from(13), Err(lfc_shared::UnknownCode(13)));
    assert_eq!(RequestKind::name_of(13), "UNKNOWN");
    assert_eq!(ErrorCode::try_from(10), Err(lfc_shared::UnknownCode(10)));
    assert_eq!(ErrorCode::name_of(10), "UNKNOWN_CODE");
}

/// Write a payload with `layout` and read it back with its sections.
fn written(layout: &Layout, fill: impl FnOnce(&mut PayloadWriter<'_>)) -> Vec<u64> {
    let mut words = vec![u64::MAX; layout.total_words()];
    {
        let mut w = PayloadWriter::new(&mut words, layout).unwrap();
        fill(&mut w);
    }
    words
}

#[test]
fn plan_batch_request_and_response_travel_vector_major() {
    use lfc_shared::messages::plan_batch::*;
    let (w0, w1) = ([1.0, 2.0, 3.0], [4.0, 5.0, 6.0]);
    let (u0, u1) = ([1.5, 2.5], [3.5, 4.5]);
    let weights: [(&[f64], &[f64]); 2] = [(&w0, &u0), (&w1, &u1)];
    let tasks = [(7, 9), (11, 13), (2, 4)];
    let layout = request_layout(3, 2, 2, 3);
    assert_eq!((layout.len(W), layout.len(U), layout.len(TASKS)), (6, 4, 6));
    let words = written(&layout, |out| write_request(out, &weights, &tasks));
    let r = PayloadReader::new(&words, &layout.sections()).unwrap();
    let (read, read_tasks) = read_request(&r, 3, 2).unwrap();
    assert_eq!(read, weights.to_vec());
    assert_eq!(read_tasks, tasks.to_vec());
    // A cell section that is not a whole number of vectors names the slot.
    let e = read_request(&r, 4, 2).unwrap_err();
    assert!(e.to_string().contains("slot 0"), "{e}");
    // The max-regret rule: the same, then the reference paths after the tasks.
    let references: [&[u32]; 3] = [&[7, 8, 9], &[11, 13], &[2, 3, 5, 4]];
    let layout = reference_request_layout(3, 2, 2, 3, 9);
    assert_eq!((layout.len(REF_OFFSETS), layout.len(REF_VERTICES)), (4, 9));
    let words = written(&layout, |out| {
        write_request(out, &weights, &tasks);
        write_references(out, &references);
    });
    let r = PayloadReader::new(&words, &layout.sections()).unwrap();
    assert_eq!(read_request(&r, 3, 2).unwrap().1, tasks.to_vec());
    assert_eq!(read_references(&r, 3).unwrap(), references.to_vec());
    let e = read_references(&r, 2).unwrap_err();
    assert!(e.to_string().contains("slot 3"), "{e}");
    assert_eq!(
        BatchRule::from_scalar(BatchRule::MaxRegret.scalar()),
        Ok(BatchRule::MaxRegret)
    );
    assert_eq!(BatchRule::from_scalar(0.0), Ok(BatchRule::EveryPair));
    assert_eq!(BatchRule::from_scalar(2.0), Ok(BatchRule::Disagreement));
    assert_eq!(BatchRule::Disagreement.scalar(), 2.0);
    assert!(!BatchRule::EveryPair.needs_references());
    assert!(BatchRule::MaxRegret.needs_references() && BatchRule::Disagreement.needs_references());
    for bad in [3.0, 0.5, -1.0, f64::NAN] {
        let e = BatchRule::from_scalar(bad).unwrap_err();
        assert!(
            e.contains("scalars[0]") && e.contains("2 (disagreement)"),
            "{e}"
        );
    }

    let paths: Vec<BatchPath> = (0..6)
        .map(|i| BatchPath {
            vertices: (0..i as u32).collect(),
            cost: i as f64 + 0.25,
        })
        .collect();
    let layout = response_layout(&paths);
    assert_eq!(layout.len(PATH_OFFSETS), 7);
    let words = written(&layout, |out| write_response(out, &paths));
    let r = PayloadReader::new(&words, &layout.sections()).unwrap();
    assert_eq!(read_response(&r, 2, 3).unwrap(), paths);
    assert!(
        read_response(&r, 2, 2).is_err(),
        "the path count must match"
    );
    // a pair left unplanned travels as an empty path
    assert!(paths[0].is_pruned() && !paths[1].is_pruned());
}

#[test]
fn sample_seed_and_samples_travel_in_place() {
    use lfc_shared::messages::sample::*;
    let layout = request_layout();
    let seed = 0x1234_5678_9abc_def0_u64;
    let words = written(&layout, |out| write_request(out, seed));
    let r = PayloadReader::new(&words, &layout.sections()).unwrap();
    assert_eq!(read_request(&r).unwrap(), seed);

    let (w, u): (Vec<f64>, Vec<f64>) = ((0..6).map(f64::from).collect(), vec![1.0, 2.0]);
    let layout = response_layout(2, 3, 1);
    let words = written(&layout, |out| write_response(out, &w, &u));
    let r = PayloadReader::new(&words, &layout.sections()).unwrap();
    assert_eq!(read_response(&r, 3, 1).unwrap(), (w, u));
    assert!(
        read_response(&r, 4, 1).is_err(),
        "6 cell weights are no samples of 4"
    );
}

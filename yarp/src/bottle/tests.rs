//! Bottle encode/decode against byte strings, each with where it comes from, and
//! property tests: the decoder never panics on random or truncated bytes.

use super::*;
use proptest::prelude::*;

/// Little-endian int32 words, the way data_rep.dox writes its examples (`[4:n]`).
fn words(ws: &[i32]) -> Vec<u8> {
    ws.iter().flat_map(|w| w.to_le_bytes()).collect()
}

#[test]
fn primes_example_from_data_rep_dox() {
    // doc/005_first_steps/data_rep.dox, "Examples": text `2 3 5 7 11 13 17 19`,
    // binary `[4:257] [4:8] [4:2] [4:3] [4:5] [4:7] [4:11] [4:13] [4:17] [4:19]`.
    let primes = [2, 3, 5, 7, 11, 13, 17, 19];
    let items: Vec<Value> = primes.iter().map(|&p| Value::Int32(p)).collect();
    let mut expected = vec![257, 8];
    expected.extend(primes);
    for g in [Generation::V3, Generation::V4] {
        assert_eq!(encode(&items, g, ListStyle::Bottle), words(&expected));
        assert_eq!(decode(&words(&expected), g).unwrap(), items);
    }
}

#[test]
fn nested_lists_example_from_data_rep_dox() {
    // data_rep.dox: text `(91 92 93) (this is a "good list")`, binary
    // `[4:256] [4:2] [4:257] [4:3] [4:91] [4:92] [4:93] [4:260] [4:4]
    //  [4:5] [5:"this"] [4:3] [3:"is"] [4:2] [2:"a"] [4:10] [10:"good list"]`:
    // that document predates 2015, when a string's length counted its NUL. Such bytes
    // still decode; YARP since then (3.12.3 observed, issue 12) writes no NUL, and so
    // does the encoder.
    let head = words(&[256, 2, 257, 3, 91, 92, 93, 260, 4]);
    let (mut old, mut new) = (head.clone(), head);
    for s in ["this", "is", "a", "good list"] {
        old.extend(words(&[s.len() as i32 + 1]));
        old.extend(s.as_bytes());
        old.push(0);
        new.extend(words(&[s.len() as i32]));
        new.extend(s.as_bytes());
    }
    let items = vec![
        Value::List(vec![Value::Int32(91), Value::Int32(92), Value::Int32(93)]),
        Value::List(
            ["this", "is", "a", "good list"]
                .iter()
                .map(|s| Value::String(s.to_string()))
                .collect(),
        ),
    ];
    assert_eq!(decode(&old, Generation::V3).unwrap(), items);
    assert_eq!(decode(&new, Generation::V3).unwrap(), items);
    assert_eq!(encode(&items, Generation::V3, ListStyle::Bottle), new);
}

#[test]
fn strings_have_no_nul_as_yarp_3_12_writes_them() {
    // Issue 12, from YARP 3.12.3: the name in the reply to `[get] [name] 0` is
    // `04 00 00 00 06 00 00 00 6a 6f 69 6e 74 30` (STRING, length 6, `joint0`); and
    // StoreString::writeRaw (BottleImpl.cpp) appends no NUL.
    let element = [
        0x04, 0x00, 0x00, 0x00, 0x06, 0x00, 0x00, 0x00, 0x6a, 0x6f, 0x69, 0x6e, 0x74, 0x30,
    ];
    let mut bytes = words(&[256, 2, 1, 0]);
    bytes.extend(element);
    let items = vec![Value::Int32(0), Value::String("joint0".into())];
    for g in [Generation::V3, Generation::V4] {
        assert_eq!(decode(&bytes, g).unwrap(), items);
        assert_eq!(encode(&items, g, ListStyle::Bottle), bytes);
    }
}

#[test]
fn vocab_is_little_endian_first_char_lowest() {
    // data_rep.dox, NetVocab: "the lowest order 8-bits as the first character";
    // ControlBoardVocabs.h: VOCAB_MOTION_DONES = createVocab('d','o','n','s').
    assert_eq!(vocab("ok"), 0x6b6f);
    assert_eq!(vocab("dons"), u32::from_le_bytes(*b"dons"));
    assert_eq!(vocab_text(u64::from(vocab("tsta"))), "tsta");
}

#[test]
fn v3_get_axes_command() {
    // Issue 5 (observed on YARP 3.12.3): `[get] [axes]` on /icub/head/rpc:i. Two vocabs
    // make a specialised list (data_rep.dox: code 256 + 9), as yarp::os::Bottle writes it.
    let items = vec![Value::vocab("get"), Value::vocab("axes")];
    let mut expected = words(&[256 + 9, 2]);
    expected.extend(b"get\0axes");
    assert_eq!(encode(&items, Generation::V3, ListStyle::Bottle), expected);
}

#[test]
fn v3_set_pos_command_is_a_mixed_list() {
    // Issue 5: `[set] [pos] j deg` -> `[ok]`. Mixed types: each element tagged (vocab 9,
    // int 1, 3.x float64 10; Bottle.h BOTTLE_TAG_FLOAT64 = 2 + 8).
    let items = vec![
        Value::vocab("set"),
        Value::vocab("pos"),
        Value::Int32(2),
        Value::Float64(12.5),
    ];
    let mut expected = words(&[256, 4, 9]);
    expected.extend(b"set\0");
    expected.extend(words(&[9]));
    expected.extend(b"pos\0");
    expected.extend(words(&[1, 2, 10]));
    expected.extend(12.5f64.to_le_bytes());
    assert_eq!(encode(&items, Generation::V3, ListStyle::Bottle), expected);
    assert_eq!(decode(&expected, Generation::V3).unwrap(), items);
}

#[test]
fn v3_axes_reply_decodes() {
    // Issue 5: `[get] [axes]` -> `[is] [axes] 6 [tsta] n t [ok]`.
    let mut bytes = words(&[256, 7, 9]);
    bytes.extend(b"is\0\0");
    bytes.extend(words(&[9]));
    bytes.extend(b"axes");
    bytes.extend(words(&[1, 6, 9]));
    bytes.extend(b"tsta");
    bytes.extend(words(&[1, 41, 10]));
    bytes.extend(1234.5f64.to_le_bytes());
    bytes.extend(words(&[9]));
    bytes.extend(b"ok\0\0");
    let items = decode(&bytes, Generation::V3).unwrap();
    assert!(items[0].is_vocab("is") && items[1].is_vocab("axes"));
    assert_eq!(items[2].as_int(), Some(6));
    assert!(items[6].is_vocab("ok"));
}

#[test]
fn vector_of_doubles_header_per_generation() {
    // Issue 5 (observed): a Vector<double> header is 0x10a on 3.12 and 0x114 on 4.0.
    let v = vec![Value::Float64(1.0), Value::Float64(-2.5)];
    let v3 = encode(&v, Generation::V3, ListStyle::Bottle);
    let v4 = encode(&v, Generation::V4, ListStyle::Bottle);
    assert_eq!(&v3[..8], &words(&[0x10a, 2])[..]);
    assert_eq!(&v4[..8], &words(&[0x114, 2])[..]);
    assert_eq!(&v3[8..16], &1.0f64.to_le_bytes());
    assert_eq!(decode(&v3, Generation::V3).unwrap(), v);
    assert_eq!(decode(&v4, Generation::V4).unwrap(), v);
    // The wrong generation does not silently misread the doubles.
    assert!(decode(&v3, Generation::V4).is_err());
    assert!(decode(&v4, Generation::V3).is_err());
}

#[test]
fn v4_thrift_call_has_no_nul() {
    // Issue 5 (observed on 4.0): a thrift call is a Bottle whose string has no NUL
    // (`getAxesRPC\0` is refused); the WireWriter writes a mixed list header.
    let call = vec![Value::String("getAxesRPC".into())];
    let mut expected = words(&[256, 1, 4, 10]);
    expected.extend(b"getAxesRPC");
    assert_eq!(encode(&call, Generation::V4, ListStyle::Wire), expected);
    assert_eq!(decode(&expected, Generation::V4).unwrap(), call);
}

#[test]
fn v4_get_axes_reply_decodes() {
    // Issue 5 (observed on 4.0): `getAxesRPC` -> `([ok]) 6`; the vocab may come as
    // VOCAB32 (9) or VOCAB64 (18), both accepted.
    let mut bytes = words(&[256, 2, 256, 1, 18]);
    bytes.extend((u64::from(vocab("ok"))).to_le_bytes());
    bytes.extend(words(&[1, 6]));
    let items = decode(&bytes, Generation::V4).unwrap();
    assert!(items[0].as_list().unwrap()[0].is_vocab("ok"));
    assert_eq!(items[1].as_int(), Some(6));
    let reply = vec![
        Value::List(vec![Value::Vocab64(u64::from(vocab("ok")))]),
        Value::Int32(6),
    ];
    assert_eq!(encode(&reply, Generation::V4, ListStyle::Wire), bytes);
}

#[test]
fn v4_float32_is_ten() {
    // Issue 5: in 4.x FLOAT32 = 10 (3.x's FLOAT64 code). A 4.x float32 decodes widened.
    let mut bytes = words(&[256, 1, 10]);
    bytes.extend(1.5f32.to_le_bytes());
    assert_eq!(
        decode(&bytes, Generation::V4).unwrap(),
        vec![Value::Float64(1.5)]
    );
}

#[test]
fn malformed_inputs_are_errors() {
    assert!(matches!(
        decode(&words(&[256, 3, 1, 5]), Generation::V3),
        Err(DecodeError::Truncated(_))
    ));
    assert!(matches!(
        decode(&words(&[256, 1, 99, 0]), Generation::V3),
        Err(DecodeError::UnknownTag { tag: 99, .. })
    ));
    assert!(matches!(
        decode(&words(&[256, 0, 7]), Generation::V3),
        Err(DecodeError::Trailing(4))
    ));
    assert!(matches!(
        decode(&words(&[256, 1, 4, -1]), Generation::V3),
        Err(DecodeError::BadLength { .. })
    ));
    // A hostile count does not allocate: it is bounded by the bytes left.
    assert!(decode(&words(&[257, i32::MAX]), Generation::V3).is_err());
    // Nesting deeper than MAX_DEPTH.
    let deep: Vec<i32> = std::iter::repeat_n([256, 1], 40).flatten().collect();
    assert_eq!(
        decode(&words(&deep), Generation::V3),
        Err(DecodeError::TooDeep)
    );
    assert!(decode(&[], Generation::V4).is_err());
}

fn value_strategy() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![
        any::<i32>().prop_map(Value::Int32),
        any::<i64>().prop_map(Value::Int64),
        (-1e9f64..1e9).prop_map(Value::Float64),
        "[a-z]{0,4}".prop_map(|s| Value::vocab(&s)),
        "[ -~]{0,12}".prop_map(Value::String),
        proptest::collection::vec(any::<u8>(), 0..8).prop_map(Value::Blob),
    ];
    leaf.prop_recursive(4, 32, 6, |inner| {
        proptest::collection::vec(inner, 0..6).prop_map(Value::List)
    })
}

fn generation_strategy() -> impl Strategy<Value = Generation> {
    prop_oneof![Just(Generation::V3), Just(Generation::V4)]
}

proptest! {
    #[test]
    fn roundtrip(items in proptest::collection::vec(value_strategy(), 0..6),
                 g in generation_strategy(),
                 wire in any::<bool>()) {
        let style = if wire { ListStyle::Wire } else { ListStyle::Bottle };
        let bytes = encode(&items, g, style);
        prop_assert_eq!(decode(&bytes, g).unwrap(), items.clone());
        let (prefix, used) = decode_prefix(&bytes, g).unwrap();
        prop_assert_eq!(used, bytes.len());
        prop_assert_eq!(prefix, items);
    }

    #[test]
    fn truncated_never_panics_and_fails(items in proptest::collection::vec(value_strategy(), 1..6),
                                        g in generation_strategy(),
                                        cut in any::<prop::sample::Index>()) {
        let bytes = encode(&items, g, ListStyle::Bottle);
        let n = cut.index(bytes.len());
        prop_assert!(decode(&bytes[..n], g).is_err());
    }

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..256),
                                g in generation_strategy()) {
        let _ = decode(&bytes, g);
        let _ = decode_prefix(&bytes, g);
    }

    #[test]
    fn random_words_never_panic(ws in proptest::collection::vec(
                                    prop_oneof![Just(256), Just(257), Just(260), Just(266), Just(276),
                                                Just(4), Just(10), Just(20), Just(18), 0..16i32,
                                                any::<i32>()], 0..48),
                                g in generation_strategy()) {
        let _ = decode(&words(&ws), g);
    }
}

#[test]
fn wire_style_specialises_thrift_number_lists_only() {
    // YARP 4.0.0's WireWriter (issue 18): a call or a struct is a mixed list
    // (`writeListHeader`); a `list<i32>` / `list<double>` is `writeListBegin(tag, n)` and the
    // raw values: 257 / 276 (4.x FLOAT64 = 20).
    let call = vec![
        Value::Int32(7),
        Value::Int32(8),
        Value::List(vec![Value::Int32(0), Value::Int32(1)]),
        Value::List(vec![Value::Float64(1.5)]),
        Value::List(vec![Value::vocab("ok")]),
        Value::List(vec![]),
    ];
    let mut expected = words(&[256, 6, 1, 7, 1, 8, 257, 2, 0, 1, 276, 1]);
    expected.extend(1.5f64.to_le_bytes());
    expected.extend(words(&[256, 1, 9]));
    expected.extend(b"ok\0\0");
    expected.extend(words(&[256, 0]));
    assert_eq!(encode(&call, Generation::V4, ListStyle::Wire), expected);
    assert_eq!(decode(&expected, Generation::V4).unwrap(), call);
    // In 3.x a list<double> would be 256 | 10.
    let v3 = encode(
        &[Value::List(vec![Value::Float64(1.5)])],
        Generation::V3,
        ListStyle::Wire,
    );
    assert_eq!(&v3[8..16], &words(&[266, 1])[..]);
}

//! The conversions on recorded buffers: small synthetic camera buffers of each pixel
//! format and field layout, made from a known frame by a camera model written apart from
//! the code under test, and tiny literal fixtures.

use super::*;

const W: usize = 6;
const H: usize = 8;

/// The frame every camera buffer below encodes: each pixel a distinct value, so any row
/// or column out of place shows.
fn truth() -> Vec<u8> {
    (0..W * H).map(|i| (i * 5 + 3) as u8).collect()
}

/// One row of grey pixels as the camera encodes it, padded to `stride` with 0xEE.
fn encode_row(format: PixelFormat, grey: &[u8], stride: usize, chroma_seed: u8) -> Vec<u8> {
    let mut out = Vec::new();
    match format {
        PixelFormat::Grey => out.extend_from_slice(grey),
        // 257·v is v exactly after scaling to 8 bits.
        PixelFormat::Y16 => {
            for &v in grey {
                out.extend_from_slice(&(u16::from(v) * 257).to_le_bytes());
            }
        }
        PixelFormat::Yuyv => {
            for (k, pair) in grey.chunks(2).enumerate() {
                let u = chroma_seed.wrapping_add(k as u8 * 37);
                out.extend_from_slice(&[pair[0], u, pair[1], u ^ 0x5A]);
            }
        }
    }
    out.resize(stride, 0xEE);
    out
}

/// A camera's buffer of the truth frame, lines given as truth rows.
fn buffer(format: PixelFormat, stride: usize, rows: &[usize]) -> Vec<u8> {
    let t = truth();
    rows.iter()
        .flat_map(|&y| encode_row(format, &t[y * W..(y + 1) * W], stride, y as u8))
        .collect()
}

/// The truth rows a camera puts on each buffer line, by the V4L2 definitions: woven
/// bottom-first puts the first field (truth's even rows) on the bottom lines; sequential
/// stores the older field first.
fn camera_lines(arrangement: Arrangement) -> Vec<usize> {
    match arrangement {
        Arrangement::Progressive | Arrangement::Woven { first: Parity::Top } => (0..H).collect(),
        Arrangement::Woven {
            first: Parity::Bottom,
        } => (0..H / 2).flat_map(|k| [2 * k + 1, 2 * k]).collect(),
        Arrangement::Sequential => (0..H).step_by(2).chain((1..H).step_by(2)).collect(),
        Arrangement::Alternate { .. } => panic!("two buffers"),
    }
}

fn strides(format: PixelFormat) -> [usize; 2] {
    let row = W * format.bytes_per_pixel();
    [row, row + 6]
}

#[test]
fn every_format_and_woven_or_sequential_layout_gives_the_truth() {
    let arrangements = [
        Arrangement::Progressive,
        Arrangement::Woven { first: Parity::Top },
        Arrangement::Woven {
            first: Parity::Bottom,
        },
        Arrangement::Sequential,
    ];
    for format in PixelFormat::PREFERENCE {
        for stride in strides(format) {
            for arrangement in arrangements {
                let buf = buffer(format, stride, &camera_lines(arrangement));
                let layout = BufferLayout::new(format, W, H, stride).unwrap();
                let mut dst = vec![0; W * H];
                convert_frame(&buf, &layout, arrangement, &mut dst).unwrap();
                assert_eq!(dst, truth(), "{format:?} stride {stride} {arrangement:?}");
                // bytesused without the last line's padding is accepted too.
                let short = &buf[..buf.len() - (stride - W * format.bytes_per_pixel())];
                let mut dst2 = vec![0; W * H];
                convert_frame(short, &layout, arrangement, &mut dst2).unwrap();
                assert_eq!(dst2, truth());
            }
        }
    }
}

#[test]
fn alternate_fields_pair_into_the_truth_with_the_second_fields_instant() {
    for format in PixelFormat::PREFERENCE {
        for stride in strides(format) {
            let layout = BufferLayout::new(format, W, H / 2, stride).unwrap();
            let even: Vec<usize> = (0..H).step_by(2).collect();
            let odd: Vec<usize> = (1..H).step_by(2).collect();
            let (first, second) = (buffer(format, stride, &even), buffer(format, stride, &odd));
            for first_parity in [Parity::Top, Parity::Bottom] {
                let other = match first_parity {
                    Parity::Top => Parity::Bottom,
                    Parity::Bottom => Parity::Top,
                };
                let mut p = FieldPairer::new(layout, first_parity);
                assert_eq!(p.push(&first, first_parity, 10, 1000).unwrap(), None);
                let f = p.push(&second, other, 11, 17_667).unwrap().unwrap();
                assert_eq!((f.width, f.height), (W, H));
                assert_eq!(f.data, truth(), "{format:?} {stride} {first_parity:?}");
                assert_eq!(f.capture_time_us, 17_667);
                assert_eq!(p.dropped_fields(), 0);
            }
        }
    }
}

#[test]
fn alternate_pairing_drops_unpaired_fields_and_never_swaps_them() {
    let layout = BufferLayout::new(PixelFormat::Grey, 2, 1, 0).unwrap();
    let mut p = FieldPairer::new(layout, Parity::Top);
    // A lone second field at the start.
    assert_eq!(p.push(&[9, 9], Parity::Bottom, 0, 0).unwrap(), None);
    assert_eq!(p.dropped_fields(), 1);
    // Two first fields in a row: the older is dropped, the newer pairs.
    assert_eq!(p.push(&[1, 1], Parity::Top, 1, 0).unwrap(), None);
    assert_eq!(p.push(&[2, 2], Parity::Top, 2, 0).unwrap(), None);
    let f = p.push(&[3, 4], Parity::Bottom, 3, 50).unwrap().unwrap();
    assert_eq!(f.data, vec![2, 2, 3, 4]);
    assert_eq!(p.dropped_fields(), 2);
    // A gap in the sequence between the fields: both go.
    assert_eq!(p.push(&[5, 5], Parity::Top, 4, 0).unwrap(), None);
    assert_eq!(p.push(&[6, 6], Parity::Bottom, 6, 0).unwrap(), None);
    assert_eq!(p.dropped_fields(), 4);
    // Sequence numbers wrap.
    assert_eq!(p.push(&[7, 7], Parity::Top, u32::MAX, 0).unwrap(), None);
    let f = p.push(&[8, 8], Parity::Bottom, 0, 60).unwrap().unwrap();
    assert_eq!((f.data, f.capture_time_us), (vec![7, 7, 8, 8], 60));
    // A field of the wrong size is an error and keeps the pending field.
    assert_eq!(p.push(&[1, 2], Parity::Top, 1, 0).unwrap(), None);
    assert!(matches!(
        p.push(&[1, 2, 3], Parity::Bottom, 2, 0),
        Err(ConvertError::WrongSize {
            expected: 2,
            got: 3,
            ..
        })
    ));
    assert_eq!(
        p.push(&[3, 4], Parity::Bottom, 2, 0).unwrap().unwrap().data,
        vec![1, 2, 3, 4]
    );
}

#[test]
fn literal_fixtures() {
    // Y16 little-endian: rounding to nearest of v·255/65535.
    let layout = BufferLayout::new(PixelFormat::Y16, 6, 1, 0).unwrap();
    let buf = [
        0x00, 0x00, 0xFF, 0xFF, 0x00, 0x80, 0x80, 0x00, 0x81, 0x00, 0x01, 0x02,
    ];
    let mut dst = [0u8; 6];
    convert_frame(&buf, &layout, Arrangement::Progressive, &mut dst).unwrap();
    // 0x0201 = 513 → 1.996 → 2; 0x0080 = 128 → 0.498 → 0; 0x0081 = 129 → 0.502 → 1.
    assert_eq!(dst, [0, 255, 128, 0, 1, 2]);

    // YUYV 2x2 woven bottom first: the first field sits on the buffer's line 1.
    let layout = BufferLayout::new(PixelFormat::Yuyv, 2, 2, 0).unwrap();
    let buf = [10, 99, 11, 98, 20, 97, 21, 96];
    let mut dst = [0u8; 4];
    convert_frame(
        &buf,
        &layout,
        Arrangement::Woven {
            first: Parity::Bottom,
        },
        &mut dst,
    )
    .unwrap();
    assert_eq!(dst, [20, 21, 10, 11]);

    // GREY 1x4 sequential: older field's lines first.
    let layout = BufferLayout::new(PixelFormat::Grey, 1, 4, 0).unwrap();
    let mut dst = [0u8; 4];
    convert_frame(&[1, 2, 3, 4], &layout, Arrangement::Sequential, &mut dst).unwrap();
    assert_eq!(dst, [1, 3, 2, 4]);
}

#[test]
fn bad_buffers_and_formats_are_errors() {
    let layout = BufferLayout::new(PixelFormat::Grey, 4, 4, 6).unwrap();
    let mut dst = vec![0; 16];
    for len in [0, 21, 25] {
        let e = convert_frame(&vec![0; len], &layout, Arrangement::Progressive, &mut dst).unwrap_err();
        assert_eq!(
            e,
            ConvertError::WrongSize {
                format: "GREY",
                width: 4,
                height: 4,
                expected: 24,
                got: len
            }
        );
        assert!(e.to_string().contains("does not fit a 4x4 GREY image"), "{e}");
    }
    for len in [22, 24] {
        assert!(convert_frame(&vec![0; len], &layout, Arrangement::Progressive, &mut dst).is_ok());
    }
    // Destination of the wrong size.
    assert!(matches!(
        convert_frame(&[0; 24], &layout, Arrangement::Progressive, &mut [0; 15]),
        Err(ConvertError::Destination {
            expected: 16,
            got: 15
        })
    ));
    // Odd heights cannot hold two fields; progressive frames may be odd.
    let odd = BufferLayout::new(PixelFormat::Grey, 2, 3, 0).unwrap();
    for a in [
        Arrangement::Woven { first: Parity::Top },
        Arrangement::Woven {
            first: Parity::Bottom,
        },
        Arrangement::Sequential,
    ] {
        assert_eq!(
            convert_frame(&[0; 6], &odd, a, &mut [0; 6]),
            Err(ConvertError::OddHeight(3))
        );
    }
    assert!(convert_frame(&[0; 6], &odd, Arrangement::Progressive, &mut [0; 6]).is_ok());
    // Alternate buffers are fields, not frames.
    assert!(matches!(
        convert_frame(
            &[0; 6],
            &odd,
            Arrangement::Alternate { first: Parity::Top },
            &mut [0; 6]
        ),
        Err(ConvertError::UnsupportedField(_))
    ));
    // Geometry.
    for (f, w, h, s) in [
        (PixelFormat::Yuyv, 3, 2, 0),
        (PixelFormat::Y16, 4, 2, 7),
        (PixelFormat::Grey, 0, 2, 0),
        (PixelFormat::Grey, 2, 0, 0),
        (PixelFormat::Grey, usize::MAX, 2, 0),
        (PixelFormat::Y16, usize::MAX / 2 + 1, 2, 0),
    ] {
        assert!(
            matches!(BufferLayout::new(f, w, h, s), Err(ConvertError::Geometry(_))),
            "{f:?} {w}"
        );
    }
}

#[test]
fn fourccs_and_fields() {
    assert_eq!(PixelFormat::from_fourcc(*b"GREY"), Ok(PixelFormat::Grey));
    assert_eq!(PixelFormat::from_fourcc(*b"Y8  "), Ok(PixelFormat::Grey));
    assert_eq!(PixelFormat::from_fourcc(*b"Y16 "), Ok(PixelFormat::Y16));
    assert_eq!(PixelFormat::from_fourcc(*b"YUYV"), Ok(PixelFormat::Yuyv));
    for f in PixelFormat::PREFERENCE {
        assert_eq!(PixelFormat::from_fourcc(f.fourcc()), Ok(f));
    }
    let e = PixelFormat::from_fourcc(*b"MJPG").unwrap_err();
    assert_eq!(e, ConvertError::UnknownFourcc("MJPG".into()));
    assert!(e.to_string().contains("GREY (Y8), Y16 and YUYV"), "{e}");
    assert_eq!(fourcc_name([b'Y', b'1', 0, 0xFF]), "Y1\\x00\\xff");

    use field::*;
    let ntsc = Some(0x0000_1000);
    let pal = Some(0x0000_00FF);
    assert_eq!(
        Arrangement::from_v4l2_field(NONE, None),
        Ok(Arrangement::Progressive)
    );
    assert_eq!(
        Arrangement::from_v4l2_field(INTERLACED, None),
        Ok(Arrangement::Woven { first: Parity::Top })
    );
    assert_eq!(
        Arrangement::from_v4l2_field(INTERLACED, pal),
        Ok(Arrangement::Woven { first: Parity::Top })
    );
    assert_eq!(
        Arrangement::from_v4l2_field(INTERLACED, ntsc),
        Ok(Arrangement::Woven {
            first: Parity::Bottom
        })
    );
    assert_eq!(
        Arrangement::from_v4l2_field(INTERLACED_TB, ntsc),
        Ok(Arrangement::Woven { first: Parity::Top })
    );
    assert_eq!(
        Arrangement::from_v4l2_field(INTERLACED_BT, None),
        Ok(Arrangement::Woven {
            first: Parity::Bottom
        })
    );
    assert_eq!(
        Arrangement::from_v4l2_field(SEQ_TB, None),
        Ok(Arrangement::Sequential)
    );
    assert_eq!(
        Arrangement::from_v4l2_field(SEQ_BT, ntsc),
        Ok(Arrangement::Sequential)
    );
    assert_eq!(
        Arrangement::from_v4l2_field(ALTERNATE, ntsc),
        Ok(Arrangement::Alternate {
            first: Parity::Bottom
        })
    );
    for f in [ANY, TOP, BOTTOM, 42] {
        assert!(matches!(
            Arrangement::from_v4l2_field(f, None),
            Err(ConvertError::UnsupportedField(_))
        ));
    }
    assert_eq!(
        Arrangement::Alternate { first: Parity::Top }.frame_height(240),
        480
    );
    assert_eq!(Arrangement::Sequential.frame_height(480), 480);
    // A standard set mixing NTSC with 625-line standards is not "M/NTSC".
    assert_eq!(standard_first_field(Some(0x0000_10FF)), Parity::Top);
}

#[test]
fn instants_are_the_second_fields_start() {
    // 30 fps: 33 333 µs a frame, 16 666 µs a field.
    let iv = 33_333;
    assert_eq!(
        frame_instant_us(1_000_000, TimestampSource::StartOfExposure, iv),
        1_016_666
    );
    assert_eq!(
        frame_instant_us(1_000_000, TimestampSource::EndOfFrame, iv),
        983_334
    );
    assert_eq!(frame_instant_us(5, TimestampSource::EndOfFrame, iv), 0);
    assert_eq!(
        field_instant_us(1_000_000, TimestampSource::StartOfExposure, iv),
        1_000_000
    );
    assert_eq!(
        field_instant_us(1_000_000, TimestampSource::EndOfFrame, iv),
        983_334
    );
    assert_eq!(
        TimestampSource::from_flags(0x0001_2000),
        TimestampSource::StartOfExposure
    );
    assert_eq!(
        TimestampSource::from_flags(0x0000_2000),
        TimestampSource::EndOfFrame
    );
    assert_eq!(timeval_us(3, 250), 3_000_250);
    assert_eq!(timeval_us(-1, 5), 5);
}

#[test]
fn the_assembler_makes_frames_of_dequeued_buffers() {
    // Y16, woven bottom first, padded lines, in a mapping larger than its data.
    let format = PixelFormat::Y16;
    let stride = W * 2 + 4;
    let mut mapping = buffer(
        format,
        stride,
        &camera_lines(Arrangement::Woven {
            first: Parity::Bottom,
        }),
    );
    let used = mapping.len() as u32;
    mapping.extend_from_slice(&[0xAB; 100]);
    let layout = BufferLayout::new(format, W, H, stride).unwrap();
    let mut a = FrameAssembler::new(
        layout,
        Arrangement::Woven {
            first: Parity::Bottom,
        },
        40_000,
    )
    .unwrap();
    assert_eq!(a.frame_size(), (W, H));
    let soe = BufferMeta {
        bytesused: used,
        flags: 0x0001_2000,
        field: field::INTERLACED_BT,
        sequence: 0,
        timestamp_us: 5_000_000,
    };
    let f = a.push(&mapping, &soe).unwrap().unwrap();
    assert_eq!(f.data, truth());
    assert_eq!(f.capture_time_us, 5_020_000);
    // A buffer the driver flags as corrupt is dropped.
    let corrupt = BufferMeta {
        flags: soe.flags | BUF_FLAG_ERROR,
        ..soe
    };
    assert_eq!(a.push(&mapping, &corrupt).unwrap(), None);
    assert_eq!(a.dropped(), 1);
    // bytesused that does not fit the layout is an error, counted.
    let short = BufferMeta { bytesused: 10, ..soe };
    assert!(matches!(
        a.push(&mapping, &short),
        Err(ConvertError::WrongSize { got: 10, .. })
    ));
    assert_eq!(a.dropped(), 2);
    // bytesused 0 means the whole buffer.
    let whole = BufferMeta { bytesused: 0, ..soe };
    assert!(a.push(&mapping[..used as usize], &whole).unwrap().is_some());

    // Alternate GREY fields: parity from the buffer's field, end-of-frame stamps.
    let layout = BufferLayout::new(PixelFormat::Grey, W, H / 2, 0).unwrap();
    let mut a = FrameAssembler::new(layout, Arrangement::Alternate { first: Parity::Top }, 40_000).unwrap();
    assert_eq!(a.frame_size(), (W, H));
    let even: Vec<usize> = (0..H).step_by(2).collect();
    let odd: Vec<usize> = (1..H).step_by(2).collect();
    let top = BufferMeta {
        bytesused: (W * H / 2) as u32,
        flags: 0x0000_2000,
        field: field::TOP,
        sequence: 41,
        timestamp_us: 1_000_000,
    };
    let bottom = BufferMeta {
        field: field::BOTTOM,
        sequence: 42,
        timestamp_us: 1_020_000,
        ..top
    };
    assert_eq!(a.push(&buffer(PixelFormat::Grey, W, &even), &top).unwrap(), None);
    let f = a
        .push(&buffer(PixelFormat::Grey, W, &odd), &bottom)
        .unwrap()
        .unwrap();
    assert_eq!(f.data, truth());
    // Its instant: the bottom field's stamp less one field period (40 ms / 2).
    assert_eq!(f.capture_time_us, 1_000_000);
    // An alternate buffer without a field parity is refused.
    let none = BufferMeta {
        field: field::NONE,
        ..top
    };
    assert!(matches!(
        a.push(&buffer(PixelFormat::Grey, W, &even), &none),
        Err(ConvertError::UnsupportedField(_))
    ));
    assert_eq!(a.dropped(), 1);

    // Two fields of odd total height cannot exist; progressive frames may be odd.
    let odd_layout = BufferLayout::new(PixelFormat::Grey, 2, 3, 0).unwrap();
    assert_eq!(
        FrameAssembler::new(odd_layout, Arrangement::Sequential, 1).err(),
        Some(ConvertError::OddHeight(3))
    );
    assert!(FrameAssembler::new(odd_layout, Arrangement::Progressive, 1).is_ok());
    assert!(FrameAssembler::new(odd_layout, Arrangement::Alternate { first: Parity::Top }, 1).is_ok());
}

//! Label maps from hand-made frames: occlusion, untrained objects, overlaps, scaling.

use image::{Rgb, RgbImage};
use pam_train::seg::data::frame_sample;
use pam_train::seg::{ClassMap, label_map};

use crate::common::{box_mask, frame, grey};

#[test]
fn each_pixel_takes_the_visible_instance_covering_it() {
    let (w, h) = (6, 4);
    // Object 7 stands in front of object 5: 5's visible mask is its box less 7's box.
    let mut visible_5 = box_mask(w, h, [0, 0, 3, 4]);
    for (u, v, p) in visible_5.enumerate_pixels_mut() {
        if (2..5).contains(&u) && (1..3).contains(&v) {
            p.0[0] = 0;
        }
    }
    let f = frame(
        grey(w, h),
        vec![
            (5, visible_5),
            (7, box_mask(w, h, [2, 1, 5, 3])),
            // Not trained: background, and it keeps the pixels it covers from later masks.
            (9, box_mask(w, h, [5, 0, 6, 4])),
            // Overlaps 7 at (4, 2) and 9 at column 5 (inconsistent data): earlier ones win.
            (3, box_mask(w, h, [4, 2, 6, 4])),
        ],
    );
    let classes = ClassMap::new(&[5, 7, 3]).unwrap();
    let map = label_map(&f, &classes);
    #[rustfmt::skip]
    let expected: Vec<u8> = vec![
        1, 1, 1, 0, 0, 0,
        1, 1, 2, 2, 2, 0,
        1, 1, 2, 2, 2, 0,
        1, 1, 1, 0, 3, 0,
    ];
    assert_eq!((map.width, map.height), (w, h));
    assert_eq!(map.labels, expected);
}

#[test]
fn a_frame_without_trained_objects_is_all_background() {
    let f = frame(grey(5, 3), vec![(2, box_mask(5, 3, [0, 0, 5, 3]))]);
    let map = label_map(&f, &ClassMap::new(&[1]).unwrap());
    assert_eq!(map.labels, vec![0; 15]);
}

#[test]
fn class_maps_follow_the_list_and_refuse_repeats() {
    let classes = ClassMap::new(&[8, 2, 15]).unwrap();
    assert_eq!(classes.class_of(2), Some(1));
    assert_eq!(classes.label_of(15), 3);
    assert_eq!(classes.label_of(4), 0);
    assert_eq!(classes.len(), 3);
    assert!(ClassMap::new(&[8, 2, 8]).is_err());
    assert!(ClassMap::new(&[]).is_err());
}

#[test]
fn half_scale_keeps_labels_as_classes() {
    // 2x2 blocks of one label each: at half size every pixel is its block's label, whichever
    // source pixel the nearest-neighbour resampling picks.
    let (w, h) = (8, 4);
    let masks = vec![
        (1, box_mask(w, h, [0, 0, 2, 2])),
        (2, box_mask(w, h, [2, 0, 6, 2])),
        (3, box_mask(w, h, [6, 2, 8, 4])),
    ];
    let rgb = RgbImage::from_fn(w, h, |u, _| Rgb([(u * 30) as u8, 0, 0]));
    let sample =
        frame_sample(&frame(rgb, masks), &ClassMap::new(&[1, 2, 3]).unwrap(), 0.5).unwrap();
    assert_eq!(sample.size(), (4, 2));
    assert_eq!(sample.labels.labels, vec![1, 2, 2, 0, 0, 0, 0, 3]);
    // At scale 1 the frame's own image comes through untouched.
    let f = frame(grey(8, 4), vec![]);
    let same = frame_sample(&f, &ClassMap::new(&[1]).unwrap(), 1.0).unwrap();
    assert_eq!(same.rgb, f.rgb);
}

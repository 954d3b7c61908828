//! Overall and class-mean accuracy on confusion cases computed by hand.

use pam_train::scores::Confusion;

#[test]
fn accuracies_of_a_hand_counted_confusion() {
    // Class 0: 2 of 3 right, class 1: 1 of 2, class 2: 1 of 1.
    let mut c = Confusion::new(3);
    c.add_all(&[0, 0, 0, 1, 1, 2], &[0, 0, 1, 1, 2, 2]);
    assert_eq!(c.total(), 6);
    assert_eq!(c.correct(), 4);
    assert_eq!(c.count(0, 1), 1);
    assert_eq!(c.count(1, 2), 1);
    assert_eq!(c.count(2, 0), 0);
    assert_eq!(c.overall_accuracy(), Some(4.0 / 6.0));
    assert_eq!(
        c.per_class_accuracy(),
        vec![Some(2.0 / 3.0), Some(0.5), Some(1.0)]
    );
    let mean = c.class_mean_accuracy().unwrap();
    assert!(
        (mean - (2.0 / 3.0 + 0.5 + 1.0) / 3.0).abs() < 1e-12,
        "{mean}"
    );
    // Overall and class-mean differ when classes are unbalanced.
    assert!((mean - 0.7222).abs() < 1e-4);
}

#[test]
fn classes_without_clouds_do_not_count_in_the_class_mean() {
    // 4 classes, class 3 never in the truth but predicted once.
    let mut c = Confusion::new(4);
    c.add_all(&[0, 1, 1, 2, 2, 2, 2], &[0, 1, 3, 2, 2, 2, 0]);
    assert_eq!(
        c.per_class_accuracy(),
        vec![Some(1.0), Some(0.5), Some(0.75), None]
    );
    let mean = c.class_mean_accuracy().unwrap();
    assert!((mean - 0.75).abs() < 1e-12, "{mean}");
    assert_eq!(c.overall_accuracy(), Some(5.0 / 7.0));
}

#[test]
fn merging_adds_counts_and_empty_has_no_accuracy() {
    let empty = Confusion::new(2);
    assert_eq!(empty.overall_accuracy(), None);
    assert_eq!(empty.class_mean_accuracy(), None);
    let mut a = Confusion::new(2);
    a.add(0, 0);
    let mut b = Confusion::new(2);
    b.add(1, 0);
    b.add(1, 1);
    a.merge(&b);
    assert_eq!(a.total(), 3);
    assert_eq!(a.count(1, 0), 1);
    assert_eq!(a.class_mean_accuracy(), Some((1.0 + 0.5) / 2.0));
}

#[test]
#[should_panic(expected = "below 2")]
fn a_class_out_of_range_is_refused() {
    Confusion::new(2).add(0, 2);
}

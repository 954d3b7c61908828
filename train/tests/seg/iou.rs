//! Per-class IoU, mean IoU and pixel accuracy on hand-made predictions.

use pam_train::scores::Confusion;

fn close(a: Option<f64>, b: f64) -> bool {
    a.is_some_and(|a| (a - b).abs() < 1e-12)
}

#[test]
fn iou_per_class_by_hand() {
    let truth: [u8; 8] = [0, 0, 1, 1, 1, 2, 0, 0];
    let predicted: [u8; 8] = [0, 1, 1, 1, 0, 2, 2, 0];
    let mut c = Confusion::new(4);
    c.add_all(&truth, &predicted);
    // Class 0: truth {0,1,6,7}, predicted {0,4,7}: 2 of 5.
    assert!(close(c.iou(0), 2.0 / 5.0));
    // Class 1: truth {2,3,4}, predicted {1,2,3}: 2 of 4.
    assert!(close(c.iou(1), 0.5));
    // Class 2: truth {5}, predicted {5,6}: 1 of 2.
    assert!(close(c.iou(2), 0.5));
    // Class 3: in neither: no IoU at all, not 0 and not 1.
    assert_eq!(c.iou(3), None);
    assert_eq!(c.per_class_iou().len(), 4);
    assert!(close(c.mean_iou(), (0.4 + 0.5 + 0.5) / 3.0));
    assert!(close(c.mean_object_iou(), 0.5));
    assert!(close(c.overall_accuracy(), 5.0 / 8.0));
    assert_eq!(c.total(), 8);
}

#[test]
fn a_class_only_predicted_scores_zero() {
    let mut c = Confusion::new(3);
    c.add_all(&[0u8, 0, 1], &[0u8, 2, 1]);
    assert!(close(c.iou(2), 0.0));
    assert!(close(c.iou(1), 1.0));
    assert!(close(c.iou(0), 0.5));
}

#[test]
fn an_empty_matrix_has_no_scores() {
    let c = Confusion::new(3);
    assert_eq!(c.overall_accuracy(), None);
    assert_eq!(c.mean_iou(), None);
    assert_eq!(c.per_class_iou(), vec![None, None, None]);
}

#[test]
fn merged_halves_equal_one_pass() {
    let truth = [0i64, 1, 2, 2, 1, 0, 0, 2];
    let predicted = [0i64, 2, 2, 1, 1, 0, 1, 2];
    let mut whole = Confusion::new(3);
    whole.add_all(&truth, &predicted);
    let mut a = Confusion::new(3);
    a.add_all(&truth[..3], &predicted[..3]);
    let mut b = Confusion::new(3);
    b.add_all(&truth[3..], &predicted[3..]);
    a.merge(&b);
    assert_eq!(a, whole);
}

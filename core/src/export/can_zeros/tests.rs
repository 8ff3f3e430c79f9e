//! The Zeros patcher on hand-written files in the layouts of CAN iCubs' boards
//! (robots-configuration: the mechanicals file a `canmotioncontrol` device includes, as
//! iCubGenova06's; and `Zeros` written in the device's own file, as the retired
//! iCubSeoul01's), and its refusals.

use super::*;
use crate::Joints;
use crate::export::icub_calib::delta_correction;

/// A mechanicals file in the layout of iCubGenova06's `head-cfw2_can0-mec.xml` (values
/// made up): tabs and spaces mixed, quoted names, comments.
const MEC: &str = "<?xml version=\"1.0\" encoding=\"UTF-8\" ?>
<!DOCTYPE params PUBLIC \"-//YARP//DTD yarprobotinterface 3.0//EN\" \"http://www.yarp.it/DTD/yarprobotinterfaceV3.0.dtd\">
<params xmlns:xi=\"http://www.w3.org/2001/XInclude\" robot=\"iCubTestCan01\" build=\"1\">
    <group name=\"GENERAL\">
        <param name=\"Joints\"> 6  </param> <!-- the number of joints -->
        <param name=\"AxisName\">       \"neck_pitch\" \"neck_roll\"    \"neck_yaw\"    \"eyes_tilt\"  \"eyes_version\"  \"eyes_vergence\" </param>
\t    <param name=\"Encoder\">          11.375       -11.375        11.375        11.375       568.880       284.440    </param>
        <!-- <param name=\"Zeros\"> 0 0 0 0 0 0 </param> -->
        <param name=\"Zeros\">            180.50        -179.2        177.70        180.00        -45.00          0.00    </param>
    </group>
    <group name=\"LIMITS\">
        <param name=\"jntPosMax\">   17 20 45 30 30 50 </param>
    </group>
</params>
";

/// `Zeros` in the device's own file, no DOCTYPE (the layout of iCubSeoul01's head-mc.xml).
const INLINE: &str = "<?xml version=\"1.0\" encoding=\"UTF-8\" ?>
  <device xmlns:xi=\"http://www.w3.org/2001/XInclude\" name=\"head_mc\" type=\"canmotioncontrol\">
<xi:include href=\"../../general.xml\" />
<group name=\"GENERAL\">
<param name=\"Joints\">       6             </param>
<param name=\"Zeros\">                              181.00     -178.60 180.00  180.00     -49.40    -0.90        </param>
</group>
</device>
";

fn row(text: &str) -> Vec<f64> {
    let (_, r) = find(text).unwrap();
    r.iter().map(|r| text[r.clone()].parse().unwrap()).collect()
}

#[test]
fn only_the_neck_columns_change_and_every_other_byte_stays() {
    let p = patch_zeros(MEC, &[(0, 1.25), (1, -0.5), (2, 2.0)]).unwrap();
    assert_eq!(p.line, 9);
    assert_eq!(
        p.tokens,
        [
            ("180.50".to_string(), "181.75".to_string()),
            ("-179.2".to_string(), "-179.70".to_string()),
            ("177.70".to_string(), "179.70".to_string()),
        ]
    );
    assert_eq!(row(&p.text), [181.75, -179.7, 179.7, 180.0, -45.0, 0.0]);
    let before: Vec<&str> = MEC.lines().collect();
    let after: Vec<&str> = p.text.lines().collect();
    assert_eq!(before.len(), after.len());
    let changed: Vec<usize> = (0..before.len())
        .filter(|&i| before[i] != after[i])
        .collect();
    assert_eq!(changed, [8], "only the Zeros line, not the commented one");
    // Outside the three tokens, the line's bytes are the same.
    assert_eq!(
        after[8]
            .replace("181.75", "180.50")
            .replace("-179.70", "-179.2")
            .replace("179.70", "177.70"),
        before[8]
    );
    let diff = p.diff(MEC, "head-cfw2_can0-mec.xml");
    assert_eq!(
        diff.lines()
            .filter(|l| l.starts_with('-') && !l.starts_with("---"))
            .count(),
        1
    );
    assert!(p.large.is_empty());
}

/// On a row of one style the round trip is exact; a token written in another style than its
/// row (`-179.2` among two-decimal values, as in iCubGenova06's row) takes the row's style
/// when it changes, and from there the round trip is exact too.
#[test]
fn a_correction_and_its_opposite_give_the_file_back() {
    let restyled = patch_zeros(MEC, &[(1, 0.0)]).unwrap().text;
    assert!(restyled.contains(" -179.20 "));
    for text in [INLINE, restyled.as_str()] {
        let c = [(0, 0.347), (1, -1.234), (2, 4.5)];
        let there = patch_zeros(text, &c).unwrap();
        let back: Vec<(usize, f64)> = c.iter().map(|(i, v)| (*i, -v)).collect();
        let again = patch_zeros(&there.text, &back).unwrap();
        assert_eq!(again.text, text);
    }
}

/// The rule read in the sources (module docs): a CAN joint reads `enc / E - zero`. A head
/// whose true angle is `reading + theta0` (headcal's `q = e + theta0`) reads its true angle
/// once `Zeros` takes the correction headcal exports.
#[test]
fn after_the_patch_the_board_reads_true_angles() {
    let zeros = row(MEC);
    let encoder = [11.375, -11.375, 11.375];
    let theta0_deg = [2.5, -1.75, 0.625];
    let signs = [1.0, 1.0, 1.0];
    let corr = delta_correction(Joints::from_array(theta0_deg.map(f64::to_radians)), signs);
    let p = patch_zeros(MEC, &[(0, corr[0]), (1, corr[1]), (2, corr[2])]).unwrap();
    let new = row(&p.text);
    for j in 0..3 {
        // A pose: raw ticks such that the old configuration reads 10 degrees.
        let reading_old = 10.0;
        let ticks = (reading_old + zeros[j]) * encoder[j];
        let truth = reading_old + theta0_deg[j];
        let reading_new = ticks / encoder[j] - new[j];
        assert!(
            (reading_new - truth).abs() < 1e-9,
            "joint {j}: {reading_new} vs {truth}"
        );
    }
}

#[test]
fn zeros_in_the_devices_own_file_are_found_too() {
    let p = patch_zeros(INLINE, &[(2, -0.5)]).unwrap();
    assert_eq!(p.line, 6);
    assert_eq!(p.tokens, [("180.00".to_string(), "179.50".to_string())]);
}

#[test]
fn refusals_say_what_is_wrong() {
    let no = MEC.replace(
        "name=\"Zeros\">            180.50",
        "name=\"Offsets\">            180.50",
    );
    assert_eq!(patch_zeros(&no, &[(0, 1.0)]), Err(CanZerosError::NoZeros));
    let two = MEC.replace(
        "<!-- <param name=\"Zeros\"> 0 0 0 0 0 0 </param> -->",
        "<param name=\"Zeros\"> 0 0 0 0 0 0 </param>",
    );
    assert_eq!(
        patch_zeros(&two, &[(0, 1.0)]),
        Err(CanZerosError::Ambiguous { lines: vec![8, 9] })
    );
    let nan = MEC.replace("-45.00", "x");
    assert!(matches!(
        patch_zeros(&nan, &[(0, 1.0)]),
        Err(CanZerosError::NotANumber { line: 9, .. })
    ));
    assert!(matches!(
        patch_zeros(MEC, &[(6, 1.0)]),
        Err(CanZerosError::BadColumns { found: 6, .. })
    ));
    assert!(matches!(
        patch_zeros(MEC, &[(1, 1.0), (1, 2.0)]),
        Err(CanZerosError::BadColumns { .. })
    ));
    assert_eq!(
        patch_zeros(MEC, &[(0, f64::NAN)]),
        Err(CanZerosError::NotFinite)
    );
    let broken = MEC.replace(
        "</group>\n    <group name=\"LIMITS\">",
        "<group name=\"LIMITS\">",
    );
    assert!(matches!(
        patch_zeros(&broken, &[(0, 1.0)]),
        Err(CanZerosError::MalformedXml { .. })
    ));
    let markup = MEC.replace("-45.00 ", "<b/>-45.00 ");
    assert_eq!(
        patch_zeros(&markup, &[(0, 1.0)]),
        Err(CanZerosError::NotPlainText { line: 9 })
    );
    let big = patch_zeros(MEC, &[(0, 12.0)]).unwrap();
    assert_eq!(big.large, [0]);
}

//! The parameters that the MPU-9150 data set's paper publishes for its five units ("In-situ
//! gyroscope calibration based on accelerometer data", ICINS 2020; the table in
//! `twelve-pos/tests/data/mpu9150-mikoff/README.md`), and our calibration mapped into that
//! paper's convention, so the two can be compared term by term.
//!
//! **Their convention** (mikoff/imu-calib, `code/imu_model.py` and
//! `code/cost_functions.py`, read for this mapping): raw `A = M f + b`, `f` in m/s^2 with
//! norm 9.81, `M = [[1+S_X, NO_Y, NO_Z], [0, 1+S_Y, NO_X], [0, 0, 1+S_Z]]`, upper
//! triangular, so its calibrated z axis is the sensor's z sensing axis (ours is the
//! sensor's x); the gyroscope `G = (I + [eps]x) (M_g w + b_g)`, `w` in the accelerometer's
//! frame. The table names `NO_X, NO_Y, NO_Z` as `m_yz, m_xy, m_xz` (degrees) and gives
//! the scale errors `S` **in percent**, not in per mille as the table's header says: read
//! as percent, the accelerometer's agree with ours to 0.01 % on all five units.
//!
//! **The mapping.** Our `K = 9.81 M Q` for the rotation `Q` between the two calibrated
//! frames (an RQ decomposition of our `K`); our `K_g` in their frame is `K_g Q^T = (I +
//! [eps]x) M_g`, whose QR decomposition gives their `eps` and `M_g`.

use nalgebra::{Matrix3, Vector3};

/// One unit's terms in the paper's convention: scale errors in percent, angles in degrees,
/// non-orthogonality as `m_yz m_xy m_xz`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Terms {
    /// Accelerometer `S_X S_Y S_Z`, percent (relative to 9.81 m/s^2).
    pub acc_scale_pct: [f64; 3],
    /// Accelerometer `m_yz m_xy m_xz`, degrees.
    pub acc_m_deg: [f64; 3],
    /// Gyroscope `S_X S_Y S_Z`, percent.
    pub gyro_scale_pct: [f64; 3],
    /// Gyroscope `m_yz m_xy m_xz`, degrees.
    pub gyro_m_deg: [f64; 3],
    /// Accelerometer-gyroscope misalignment `eps_x eps_y eps_z`, degrees.
    pub eps_deg: [f64; 3],
}

/// The published terms of units #1..#5 (`imu0.log` .. `imu4.log`).
pub const PUBLISHED: [Terms; 5] = [
    Terms {
        acc_scale_pct: [0.363, 0.315, 0.647],
        acc_m_deg: [0.123, 0.02, 0.317],
        gyro_scale_pct: [0.041, 0.457, 0.826],
        gyro_m_deg: [-0.034, -0.12, 0.806],
        eps_deg: [0.03, -0.364, -0.074],
    },
    Terms {
        acc_scale_pct: [0.471, 0.482, 0.932],
        acc_m_deg: [-0.284, -0.01, 0.145],
        gyro_scale_pct: [0.007, 0.26, -0.179],
        gyro_m_deg: [-0.639, 0.21, 0.262],
        eps_deg: [-0.565, 0.013, 0.069],
    },
    Terms {
        acc_scale_pct: [0.382, 0.355, 0.78],
        acc_m_deg: [0.26, -0.012, 0.282],
        gyro_scale_pct: [-0.058, 0.277, 0.242],
        gyro_m_deg: [0.15, -0.072, 0.876],
        eps_deg: [0.142, -0.482, -0.079],
    },
    Terms {
        acc_scale_pct: [0.263, 0.448, 0.721],
        acc_m_deg: [-0.009, -0.028, -0.104],
        gyro_scale_pct: [0.227, 0.599, 0.308],
        gyro_m_deg: [-0.105, 0.025, 0.072],
        eps_deg: [-0.102, -0.129, 0.015],
    },
    Terms {
        acc_scale_pct: [0.251, 0.286, 0.804],
        acc_m_deg: [0.056, 0.0, 0.191],
        gyro_scale_pct: [0.226, 0.57, 0.853],
        gyro_m_deg: [0.08, 0.178, 0.497],
        eps_deg: [0.077, -0.223, 0.075],
    },
];

/// The published gyroscope bias of units #1..#5, deg/s.
pub const PUBLISHED_GYRO_BIAS: [[f64; 3]; 5] = [
    [1.146, -0.401, 1.261],
    [-0.573, 1.089, 0.286],
    [0.573, -0.344, 1.261],
    [-1.261, 1.031, 4.813],
    [-1.031, 0.401, 1.432],
];

/// Our accelerometer `K` (m/s^2 per g: the logs are in m/s^2) and gyroscope `K_g` (rad/s
/// per rad/s) in the paper's convention (see the module docs).
pub fn terms(k: &Matrix3<f64>, k_g: &Matrix3<f64>) -> Terms {
    // RQ of K: with J the exchange matrix, (J K)^T = Q1 R1 gives K = (J R1^T J)(J Q1^T),
    // an upper-triangular factor times an orthogonal one; signs make the diagonal positive.
    let j = Matrix3::new(0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0);
    let qr = (j * k).transpose().qr();
    let mut upper = j * qr.r().transpose() * j;
    let mut frame = j * qr.q().transpose();
    for i in 0..3 {
        if upper[(i, i)] < 0.0 {
            upper.set_column(i, &(-upper.column(i)));
            frame.set_row(i, &(-frame.row(i)));
        }
    }
    let m_acc = upper / 9.81;
    // K_g in their frame, = E M_g with E a rotation and M_g upper triangular (QR).
    let qr = (k_g * frame.transpose()).qr();
    let (mut e, mut m_g) = (qr.q(), qr.r());
    for i in 0..3 {
        if m_g[(i, i)] < 0.0 {
            m_g.set_row(i, &(-m_g.row(i)));
            e.set_column(i, &(-e.column(i)));
        }
    }
    let eps = Vector3::new(
        e[(2, 1)] - e[(1, 2)],
        e[(0, 2)] - e[(2, 0)],
        e[(1, 0)] - e[(0, 1)],
    ) / 2.0;
    let scale =
        |m: &Matrix3<f64>| -> [f64; 3] { std::array::from_fn(|i| (m[(i, i)] - 1.0) * 100.0) };
    let no = |m: &Matrix3<f64>| [m[(1, 2)], m[(0, 1)], m[(0, 2)]].map(f64::to_degrees);
    Terms {
        acc_scale_pct: scale(&m_acc),
        acc_m_deg: no(&m_acc),
        gyro_scale_pct: scale(&m_g),
        gyro_m_deg: no(&m_g),
        eps_deg: eps.map(f64::to_degrees).into(),
    }
}

impl Terms {
    /// The gyroscope's 9 terms in order: scales (percent), then `m`, then `eps` (degrees).
    pub fn gyro(&self) -> [f64; 9] {
        std::array::from_fn(|i| match i {
            0..3 => self.gyro_scale_pct[i],
            3..6 => self.gyro_m_deg[i - 3],
            _ => self.eps_deg[i - 6],
        })
    }
}

/// The gyroscope's 9 terms of `t` ([`Terms::gyro`]) and our sd of each, approximately: a
/// scale's from the diagonal of `matrix_std` (percent), an angle's the rms of its
/// off-diagonal entries (degrees; the fit keeps no full covariance of `K_g`'s entries
/// beside the one of `K_g^-1`).
pub fn gyro_terms_with_sd(t: &Terms, matrix_std: &Matrix3<f64>) -> [(f64, f64); 9] {
    let off = (0..3)
        .flat_map(|a| (0..3).filter(move |&b| b != a).map(move |b| (a, b)))
        .map(|(a, b)| matrix_std[(a, b)].powi(2))
        .sum::<f64>()
        / 6.0;
    let angle_sd = off.sqrt().to_degrees();
    let terms = t.gyro();
    std::array::from_fn(|i| {
        let sd = if i < 3 {
            matrix_std[(i, i)] * 100.0
        } else {
            angle_sd
        };
        (terms[i], sd)
    })
}

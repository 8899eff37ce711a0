use crate::Error;

// WGS-84 defining and derived constants (NIMA TR8350.2, 3rd ed., Tables 3.1-3.4).
const GAMMA_E: f64 = 9.780_325_335_9; // normal gravity at the equator, m/s^2
const SOMIGLIANA_K: f64 = 0.001_931_852_652_41;
const E2: f64 = 0.006_694_379_990_13; // first eccentricity squared
const SEMI_MAJOR: f64 = 6_378_137.0; // m
const FLATTENING: f64 = 1.0 / 298.257_223_563;
const M_RATIO: f64 = 0.003_449_786_506_84; // omega^2 a^2 b / GM

/// WGS-84 normal gravity magnitude in m/s^2 at a geodetic latitude (radians) and an
/// ellipsoidal height (metres).
///
/// Uses Somigliana's closed formula on the ellipsoid and the second-order free-air
/// expansion in height (NIMA TR8350.2, Eqs. 4-1 and 4-3). Normal gravity differs from
/// true local gravity by gravity anomalies, typically below 5e-4 m/s^2 (50 ppm); the
/// height series is accurate to about 1e-7 m/s^2 below 20 km.
///
/// # Errors
/// [`Error::InvalidParameter`] when the latitude is outside [-pi/2, pi/2], the height
/// outside [-12 km, 50 km], or either is not finite.
///
/// # Example
/// ```
/// use accel_model::local_gravity;
/// let g = local_gravity(45f64.to_radians(), 0.0)?;
/// assert!((g - 9.806_199).abs() < 1e-5);
/// # Ok::<(), accel_model::Error>(())
/// ```
pub fn local_gravity(latitude_rad: f64, height_m: f64) -> Result<f64, Error> {
    if latitude_rad.is_nan() || latitude_rad.abs() > std::f64::consts::FRAC_PI_2 {
        return Err(Error::InvalidParameter {
            name: "latitude_rad",
            value: latitude_rad,
            reason: "geodetic latitude must lie in [-pi/2, pi/2] radians",
        });
    }
    if !(-12_000.0..=50_000.0).contains(&height_m) {
        return Err(Error::InvalidParameter {
            name: "height_m",
            value: height_m,
            reason: "the free-air series holds for heights in [-12 km, 50 km]",
        });
    }
    let s2 = latitude_rad.sin().powi(2);
    let gamma0 = GAMMA_E * (1.0 + SOMIGLIANA_K * s2) / (1.0 - E2 * s2).sqrt();
    let a = SEMI_MAJOR;
    let h = height_m;
    Ok(gamma0
        * (1.0 - 2.0 / a * (1.0 + FLATTENING + M_RATIO - 2.0 * FLATTENING * s2) * h
            + 3.0 * h * h / (a * a)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_values() {
        // Equator and pole values of WGS-84 normal gravity (TR8350.2 Table 3.4).
        assert!((local_gravity(0.0, 0.0).unwrap() - 9.780_325_335_9).abs() < 1e-9);
        let pole = local_gravity(std::f64::consts::FRAC_PI_2, 0.0).unwrap();
        assert!((pole - 9.832_184_937_8).abs() < 1e-8, "{pole}");
        // Free-air gradient is about -3.086e-6 s^-2.
        let g0 = local_gravity(0.8, 0.0).unwrap();
        let g1 = local_gravity(0.8, 1000.0).unwrap();
        assert!(((g1 - g0) / 1000.0 + 3.086e-6).abs() < 1e-8);
    }

    #[test]
    fn rejects_bad_input() {
        assert!(local_gravity(f64::NAN, 0.0).is_err());
        assert!(local_gravity(2.0, 0.0).is_err());
        assert!(local_gravity(0.0, 1e6).is_err());
        assert!(local_gravity(0.0, f64::INFINITY).is_err());
    }
}

//! The report's text: the parameter tables (accelerometer and gyroscope), wrapped.

use super::*;

/// `"1 pose"`, `"2 poses"`.
pub(super) fn count(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

/// Splits `text` into lines of at most `width` characters at spaces.
pub(super) fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines = vec![String::new()];
    for word in text.split_whitespace() {
        let last = lines.last_mut().expect("never empty");
        if !last.is_empty() && last.len() + 1 + word.len() > width {
            lines.push(word.to_string());
        } else {
            if !last.is_empty() {
                last.push(' ');
            }
            last.push_str(word);
        }
    }
    lines
}

/// The unit of a parameter of the table: biases are in the input's units, scale factors
/// in input units per g, cross-axis terms are ratios.
pub(super) fn unit_of(name: &str) -> &'static str {
    if name.starts_with("bias") {
        "input units"
    } else if name.starts_with("scale") {
        "input / g"
    } else {
        "ratio"
    }
}

/// The text panel's lines; `|` separates table columns.
pub(super) fn table_lines(q: &crate::quality::FitQuality) -> Vec<String> {
    let mut lines = vec![
        format!(
            "model: {} ({}, {})",
            q.model_label(),
            count(q.poses, "pose", "poses"),
            count(q.dof, "degree of freedom", "degrees of freedom")
        ),
        format!(
            "noise scale: {} (factor {:.2}, chi-square {:.2})",
            match q.noise_source {
                crate::quality::NoiseSource::WithinPose if q.extra_pose_sd_mg > 0.0 => format!(
                    "within-pose scatter + {:.3} mg per pose",
                    q.extra_pose_sd_mg
                ),
                crate::quality::NoiseSource::WithinPose => "within-pose scatter".into(),
                crate::quality::NoiseSource::Residuals => "residuals".into(),
            },
            q.noise_scale,
            q.chi2
        ),
        format!(
            "predicted norm error: rms {:.3} mg, largest {:.3} mg",
            q.predicted_norm_error.rms_mg, q.predicted_norm_error.max_mg
        ),
    ];
    // How firm the per-pose error behind it is: it rests on the spare poses (a prior's
    // share of the predicted error does not scale with it, so it gets its own line).
    if let Some(k) = q.stated_error_upper_factor_95 {
        lines.push(format!(
            "error per pose: at most {k:.2}x the stated at 95 % ({:.1} spare poses)",
            q.dof_effective.unwrap_or(q.dof as f64)
        ));
    }
    lines.extend([String::new(), "parameter|value|unit|std|mg at 1 g".into()]);
    for par in &q.parameters {
        lines.push(if par.fitted {
            format!(
                "{}|{}|{}|{}|{:.3}",
                par.name,
                significant(par.value, 6),
                unit_of(&par.name),
                significant(par.std, 3),
                par.std_g * 1e3
            )
        } else {
            format!("{}|not fitted|{}", par.name, unit_of(&par.name))
        });
    }
    if let Some(choice) = &q.model_choice {
        lines.push(String::new());
        lines.push(format!("model choice: {}", choice.label()));
        for c in &choice.candidates {
            let f = |v: Option<f64>| v.map_or("n/a".into(), |v| format!("{v:.3}"));
            lines.push(format!(
                "  {}: leave-one-out {} mg, sphere {} mg",
                c.label(),
                f(c.loo_rms_mg),
                f(c.predicted_rms_mg)
            ));
        }
    }
    if !q.weak.is_empty() {
        lines.push(String::new());
        lines.push("weak (add poses to fix):".into());
        for w in &q.weak {
            lines.push(format!("  {}:", w.name));
            for line in wrap(&w.advice, TABLE_WRAP) {
                lines.push(format!("    {line}"));
            }
        }
    }
    lines
}

/// Characters per line of wrapped advice in the text panel (600 px at 14 px sans-serif).
pub(super) const TABLE_WRAP: usize = 70;

/// The gyroscope's text panel; `|` separates table columns.
pub(super) fn gyro_table_lines(g: &crate::gyro::GyroRecord) -> Vec<String> {
    let u = &g.units;
    let held = g
        .held_out_rms_deg
        .map_or(String::new(), |h| format!(", held out {h:.3} deg"));
    let mut lines = vec![
        format!(
            "gyroscope: G = b_g + K_g w, w in rad/s ({})",
            count(g.moves.len(), "move", "moves")
        ),
        format!(
            "moves rms: nominal {:.3} deg, fitted {:.3} deg{held}",
            g.nominal_rms_deg, g.rms_deg
        ),
        String::new(),
        "parameter|value|unit|std".into(),
    ];
    for (k, axis) in ["x", "y", "z"].iter().enumerate() {
        lines.push(format!(
            "bias {axis}|{}|{u}|{}",
            significant(g.bias[k], 6),
            significant(g.bias_std[k], 3)
        ));
    }
    for (i, row) in ["x", "y", "z"].iter().enumerate() {
        for (j, col) in ["x", "y", "z"].iter().enumerate() {
            lines.push(format!(
                "K_g {row}{col}|{}|{u} per rad/s|{}",
                significant(g.matrix[i][j], 6),
                significant(g.matrix_std[i][j], 3)
            ));
        }
    }
    if let Some(d) = &g.decomposition {
        // Each term, its sd on the line below (none in a file written before the sds).
        let three = |v: &[f64; 3], digits: usize| v.map(|x| significant(x, digits)).join(" ");
        lines.push(String::new());
        let terms = [
            (
                format!("scale factors, {u} per rad/s: {}", three(&d.scale, 6)),
                &d.scale_std,
            ),
            (
                format!("non-orthogonality, rad: {}", three(&d.non_orthogonality, 3)),
                &d.non_orthogonality_std,
            ),
            (
                format!(
                    "triad rotation (rotation vector), deg: {}",
                    d.rotation_deg.map(|x| format!("{x:+.3}")).join(" ")
                ),
                &d.rotation_deg_std,
            ),
        ];
        for (term, sd) in terms {
            lines.extend(wrap(&term, TABLE_WRAP));
            if sd.iter().any(|&x| x != 0.0) {
                lines.push(format!("    sd {}", three(sd, 2)));
            }
        }
    }
    if !g.weak.is_empty() {
        lines.push(String::new());
        lines.push("weak (add turns to fix):".into());
        for w in &g.weak {
            for line in wrap(w, TABLE_WRAP) {
                lines.push(format!("  {line}"));
            }
        }
    }
    lines
}

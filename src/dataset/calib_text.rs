//! Readers of the calibration text files (calib/*.txt), step by step as the
//! tools their users run read them: `kennel validate` checks the files with
//! these, so a file it passes is one those tools can load.

/// The numbers of an OCamCalib `calib_results.txt`-style file.
#[derive(Clone, Debug, PartialEq)]
pub struct OcamFile {
    pub ss: Vec<f64>,
    /// As stored (the rig's files: highest order first).
    pub invpol: Vec<f64>,
    pub center_row: f64,
    pub center_col: f64,
    pub affine_cde: [f64; 3],
    pub height: u32,
    pub width: u32,
}

/// OCamCalib's C reader holds at most this many polynomial terms
/// (`MAX_POL_LENGTH` in its ocam_functions.h).
const OCAM_MAX_POL_LENGTH: usize = 64;

/// A cursor over a text, with the steps of C's `fgets` and `fscanf`.
struct Scanner<'a> {
    rest: &'a str,
}

impl<'a> Scanner<'a> {
    /// `fgets`: the rest of the current line, newline consumed.
    fn line(&mut self) -> Result<&'a str, String> {
        if self.rest.is_empty() {
            return Err("unexpected end of file".into());
        }
        let (line, rest) = self.rest.split_once('\n').unwrap_or((self.rest, ""));
        self.rest = rest;
        Ok(line)
    }

    /// `fscanf(f, "\n")`: skips any whitespace, newlines included.
    fn skip_ws(&mut self) {
        self.rest = self.rest.trim_start();
    }

    /// The next whitespace-separated token (`%d` / `%lf` skip leading whitespace).
    fn token(&mut self) -> Result<&'a str, String> {
        self.skip_ws();
        let end = self
            .rest
            .find(char::is_whitespace)
            .unwrap_or(self.rest.len());
        if end == 0 {
            return Err("unexpected end of file".into());
        }
        let (tok, rest) = self.rest.split_at(end);
        self.rest = rest;
        Ok(tok)
    }

    fn float(&mut self, what: &str) -> Result<f64, String> {
        let t = self.token()?;
        t.parse()
            .map_err(|_| format!("{what}: '{t}' is not a number"))
    }

    fn int(&mut self, what: &str) -> Result<usize, String> {
        let t = self.token()?;
        t.parse()
            .map_err(|_| format!("{what}: '{t}' is not a whole number"))
    }

    /// One section's comment line (after the whitespace before it).
    fn comment(&mut self, section: &str) -> Result<(), String> {
        self.skip_ws();
        let line = self.line()?;
        if line.starts_with('#') {
            Ok(())
        } else {
            Err(format!(
                "the {section} section must open with one '#' comment line, found '{line}'"
            ))
        }
    }

    /// A count then that many numbers.
    fn polynomial(&mut self, what: &str) -> Result<Vec<f64>, String> {
        let n = self.int(what)?;
        if n == 0 || n > OCAM_MAX_POL_LENGTH {
            return Err(format!(
                "{what}: {n} terms, expected 1..={OCAM_MAX_POL_LENGTH}"
            ));
        }
        (0..n).map(|_| self.float(what)).collect()
    }
}

/// Reads an OCamCalib file as its C reader (`get_ocam_model`) does: per
/// section one comment line, whitespace, then the numbers: ss (count,
/// terms), invpol (count, terms), centre (row, column), affine c d e, image
/// height and width. Stricter than the C reader in one way: each comment
/// line must start with '#', where that reader would misread silently.
pub fn read_ocam_txt(text: &str) -> Result<OcamFile, String> {
    let mut sc = Scanner { rest: text };
    sc.comment("ss")?;
    let ss = sc.polynomial("ss")?;
    sc.comment("invpol")?;
    let invpol = sc.polynomial("invpol")?;
    sc.comment("center")?;
    let (center_row, center_col) = (sc.float("center")?, sc.float("center")?);
    sc.comment("affine")?;
    let affine_cde = [
        sc.float("affine")?,
        sc.float("affine")?,
        sc.float("affine")?,
    ];
    sc.comment("image size")?;
    let (height, width) = (sc.int("image size")?, sc.int("image size")?);
    sc.skip_ws();
    if !sc.rest.is_empty() {
        return Err(format!(
            "unexpected text after the image size: '{}'",
            sc.line()?
        ));
    }
    Ok(OcamFile {
        ss,
        invpol,
        center_row,
        center_col,
        affine_cde,
        height: u32::try_from(height).map_err(|e| e.to_string())?,
        width: u32::try_from(width).map_err(|e| e.to_string())?,
    })
}

/// `rows` lines of `cols` numbers each, from `lines`.
fn matrix<'a>(
    lines: &mut impl Iterator<Item = &'a str>,
    rows: usize,
    cols: usize,
) -> Result<Vec<Vec<f64>>, String> {
    (0..rows)
        .map(|r| {
            let line = lines
                .next()
                .ok_or_else(|| format!("row {r}: unexpected end of file"))?;
            let v: Vec<f64> = line
                .split_whitespace()
                .map(|t| {
                    t.parse()
                        .map_err(|_| format!("row {r}: '{t}' is not a number"))
                })
                .collect::<Result<_, _>>()?;
            if v.len() != cols {
                return Err(format!("row {r}: {} numbers, expected {cols}", v.len()));
            }
            Ok(v)
        })
        .collect()
}

fn expect_line<'a>(lines: &mut impl Iterator<Item = &'a str>, want: &str) -> Result<(), String> {
    match lines.next() {
        Some(l) if l.trim() == want => Ok(()),
        Some(l) => Err(format!("expected '{want}', found '{l}'")),
        None => Err(format!("expected '{want}', found the end of the file")),
    }
}

fn nothing_after<'a>(mut lines: impl Iterator<Item = &'a str>) -> Result<(), String> {
    match lines.find(|l| !l.trim().is_empty()) {
        Some(l) => Err(format!("unexpected line '{l}'")),
        None => Ok(()),
    }
}

/// An `*_intrinsic.txt`: "intrinsic", the 3x3 camera matrix (last row
/// 0 0 1), "distortion", then k1 k2 p1 p2 k3. Returns (K, distortion).
pub fn read_intrinsic_txt(text: &str) -> Result<([[f64; 3]; 3], [f64; 5]), String> {
    let mut lines = text.lines();
    expect_line(&mut lines, "intrinsic")?;
    let k = matrix(&mut lines, 3, 3)?;
    if k[2] != [0.0, 0.0, 1.0] || k[0][1] != 0.0 || k[1][0] != 0.0 {
        return Err(format!(
            "the camera matrix must be [fx 0 cx; 0 fy cy; 0 0 1], got {k:?}"
        ));
    }
    expect_line(&mut lines, "distortion")?;
    let d = matrix(&mut lines, 1, 5)?;
    nothing_after(lines)?;
    let row = |r: usize| [k[r][0], k[r][1], k[r][2]];
    Ok((
        [row(0), row(1), row(2)],
        [d[0][0], d[0][1], d[0][2], d[0][3], d[0][4]],
    ))
}

/// An `extrinsic_*.txt`: "extrinsic" then the 4x4 camera_from_lidar, row
/// major, translation in millimetres, last row 0 0 0 1, its 3x3 orthonormal
/// (a rotation, or a rotation with a reflection, as the PAL's calibration).
pub fn read_extrinsic_txt(text: &str) -> Result<[[f64; 4]; 4], String> {
    let mut lines = text.lines();
    expect_line(&mut lines, "extrinsic")?;
    let m = matrix(&mut lines, 4, 4)?;
    nothing_after(lines)?;
    if m[3] != [0.0, 0.0, 0.0, 1.0] {
        return Err(format!("last row {:?}, expected 0 0 0 1", m[3]));
    }
    for i in 0..3 {
        for j in 0..3 {
            let dot: f64 = (0..3).map(|k| m[i][k] * m[j][k]).sum();
            let want = if i == j { 1.0 } else { 0.0 };
            if (dot - want).abs() > 1e-6 {
                return Err(format!(
                    "the 3x3 is not orthonormal (rows {i} . {j} = {dot})"
                ));
            }
        }
    }
    let row = |r: usize| [m[r][0], m[r][1], m[r][2], m[r][3]];
    Ok([row(0), row(1), row(2), row(3)])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::calib::{extrinsic_txt, intrinsic_txt, pal_ocam_txt};
    use kennel_render::ocam::OcamModel;
    use kennel_render::pinhole::PinholeModel;
    use kennel_render::rig::Rig;

    #[test]
    fn the_written_ocam_file_reads_back_as_the_c_reader_reads_it() {
        let m = OcamModel::pal(1);
        let f = read_ocam_txt(&pal_ocam_txt(&m)).unwrap();
        assert_eq!(f.invpol, m.invpol);
        assert_eq!(f.invpol.len(), 14);
        assert_eq!((f.height, f.width), (2048, 2448));
        assert_eq!((f.center_row, f.center_col), (m.center_row, m.center_col));
        assert_eq!(f.affine_cde, [m.c, m.d, m.e]);
        assert_eq!(f.ss, crate::dataset::calib::fit_ss(&m));
    }

    #[test]
    fn an_ocam_section_with_two_comment_lines_is_rejected() {
        // the C reader skips one line per section and would read '#' as the count
        let good = pal_ocam_txt(&OcamModel::pal(1));
        let bad = good.replacen("\n\n", "\n#a second comment line\n\n", 1);
        let e = read_ocam_txt(&bad).unwrap_err();
        assert!(e.contains("ss") && e.contains("not a whole number"), "{e}");
        let short = &good[..good.find("#affine").unwrap()];
        assert!(read_ocam_txt(short).is_err());
    }

    #[test]
    fn c_style_exponents_and_the_published_layout_parse() {
        let text = "#polynomial coefficients for the DIRECT mapping function\n\n\
                    3 -2.388e+02 0.000000e+00 1.6e-03 \n\n\
                    #inverse\n\n2 1.5e+02 -3.0\n\n#center\n\n1008.9 1222.8\n\n\
                    #affine\n\n1.0 0.0 0.0\n\n#image size\n\n2048 2448\n";
        let f = read_ocam_txt(text).unwrap();
        assert_eq!(f.ss, vec![-238.8, 0.0, 0.0016]);
        assert_eq!(f.invpol, vec![150.0, -3.0]);
        assert_eq!((f.center_row, f.center_col), (1008.9, 1222.8));
    }

    #[test]
    fn intrinsic_and_extrinsic_files_read_back() {
        let p = PinholeModel::thermal(1);
        let (k, d) = read_intrinsic_txt(&intrinsic_txt(&p)).unwrap();
        assert!((k[0][0] - p.fx).abs() < 1e-6 && (k[1][2] - p.cy).abs() < 1e-6);
        assert!((d[0] - p.dist[0]).abs() < 1e-8);
        let rig = Rig::panommocc(0.0, 0.0);
        let e = read_extrinsic_txt(&extrinsic_txt(&rig.pal)).unwrap();
        assert!((e[0][3] - rig.pal.translation_m.x * 1000.0).abs() < 1e-5);
        // the PAL's 3x3 carries the calibration's reflection
        let det = e[0][0] * (e[1][1] * e[2][2] - e[1][2] * e[2][1])
            - e[0][1] * (e[1][0] * e[2][2] - e[1][2] * e[2][0])
            + e[0][2] * (e[1][0] * e[2][1] - e[1][1] * e[2][0]);
        assert!((det + 1.0).abs() < 1e-6, "{det}");
    }

    #[test]
    fn malformed_calibration_text_is_rejected() {
        let p = PinholeModel::polar(1);
        let good = intrinsic_txt(&p);
        let four_terms = good.rsplit_once(' ').unwrap().0.to_string() + "\n";
        assert!(read_intrinsic_txt(&four_terms)
            .unwrap_err()
            .contains("expected 5"));
        assert!(read_intrinsic_txt(&good.replace("0 0 1", "0 0 2")).is_err());
        let rig = Rig::panommocc(0.0, 0.0);
        let e = extrinsic_txt(&rig.thermal);
        assert!(read_extrinsic_txt(&e.replace("0 0 0 1", "0 0 1 1")).is_err());
        let lines: Vec<&str> = e.lines().collect();
        let scaled = e.replace(lines[1], "2 0 0 0");
        assert!(read_extrinsic_txt(&scaled)
            .unwrap_err()
            .contains("orthonormal"));
        assert!(read_extrinsic_txt(&lines[..4].join("\n")).is_err());
    }
}

//! Encoders for the contract's file types: JPEG/PNG images, npy, npz, LiDAR bin.
//! All are deterministic: the same input gives the same bytes.

use anyhow::Result;
use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{ExtendedColorType, ImageEncoder};
use npyz::WriterBuilder;
use std::io::{Cursor, Write};

/// JPEG of an RGB8 image (4:2:0 chroma subsampling, as cameras write;
/// libjpeg-turbo's accurate integer DCT, baseline Huffman tables).
///
/// libjpeg-turbo's SIMD paths give the bytes of its plain C path for these
/// settings, so the bytes do not depend on the CPU's vector extensions
/// (`jpeg_bytes_do_not_depend_on_simd` checks it).
pub fn jpeg_rgb(width: u32, height: u32, rgb: &[u8], quality: u8) -> Result<Vec<u8>> {
    let (w, h) = (width as usize, height as usize);
    anyhow::ensure!(
        rgb.len() == w * h * 3,
        "JPEG of {w} x {h} RGB pixels given {} bytes",
        rgb.len()
    );
    let mut c = turbojpeg::Compressor::new()?;
    c.set_quality(i32::from(quality))?;
    c.set_subsamp(turbojpeg::Subsamp::Sub2x2)?;
    let image = turbojpeg::Image {
        pixels: rgb,
        width: w,
        pitch: w * 3,
        height: h,
        format: turbojpeg::PixelFormat::RGB,
    };
    Ok(c.compress_to_vec(image)?)
}

fn png(width: u32, height: u32, data: &[u8], color: ExtendedColorType) -> Result<Vec<u8>> {
    let mut buf = Vec::new();
    PngEncoder::new_with_quality(&mut buf, CompressionType::Fast, FilterType::Sub)
        .write_image(data, width, height, color)?;
    Ok(buf)
}

/// PNG of an RGB8 image.
pub fn png_rgb(width: u32, height: u32, rgb: &[u8]) -> Result<Vec<u8>> {
    png(width, height, rgb, ExtendedColorType::Rgb8)
}

/// PNG of an RGBA8 image.
pub fn png_rgba(width: u32, height: u32, rgba: &[u8]) -> Result<Vec<u8>> {
    png(width, height, rgba, ExtendedColorType::Rgba8)
}

/// PNG of an 8-bit grey image.
pub fn png_gray8(width: u32, height: u32, v: &[u8]) -> Result<Vec<u8>> {
    png(width, height, v, ExtendedColorType::L8)
}

/// PNG of a 16-bit grey image.
pub fn png_gray16(width: u32, height: u32, v: &[u16]) -> Result<Vec<u8>> {
    // the encoder takes 16-bit samples as native-endian byte pairs: the
    // slice's own bytes, without a copy
    png(
        width,
        height,
        bytemuck::cast_slice(v),
        ExtendedColorType::L16,
    )
}

/// npy bytes of an int64 array of shape (rows, 4).
pub fn npy_i64_rows(rows: &[[i64; 4]]) -> Result<Vec<u8>> {
    let mut buf = Vec::new();
    {
        let mut w = npyz::WriteOptions::<i64>::new()
            .default_dtype()
            .shape(&[rows.len() as u64, 4])
            .writer(&mut buf)
            .begin_nd()?;
        w.extend(rows.iter().flatten().copied())?;
        w.finish()?;
    }
    Ok(buf)
}

/// npy bytes of a uint8 array of the given shape (C order).
pub fn npy_u8(shape: &[u64], data: &[u8]) -> Result<Vec<u8>> {
    let mut buf = Vec::new();
    {
        let mut w = npyz::WriteOptions::<u8>::new()
            .default_dtype()
            .shape(shape)
            .writer(&mut buf)
            .begin_nd()?;
        w.extend(data.iter().copied())?;
        w.finish()?;
    }
    Ok(buf)
}

/// npz bytes (a deflated zip of `NAME.npy` members, as `np.savez_compressed`),
/// with fixed timestamps so the bytes are reproducible.
pub fn npz(members: &[(&str, Vec<u8>)]) -> Result<Vec<u8>> {
    let mut zip = zip::ZipWriter::new(Cursor::new(Vec::new()));
    let opts = zip::write::FileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .last_modified_time(zip::DateTime::default())
        .unix_permissions(0o644);
    for (name, data) in members {
        zip.start_file(format!("{name}.npy"), opts)?;
        zip.write_all(data)?;
    }
    Ok(zip.finish()?.into_inner())
}

/// The LiDAR file: float32 little-endian rows x, y, z, intensity, dt.
pub fn lidar_bin(rows: &[[f32; 5]]) -> Vec<u8> {
    rows.iter()
        .flatten()
        .flat_map(|v| v.to_le_bytes())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn npy_header_and_payload() {
        let b = npy_i64_rows(&[[1, 2, 3, 4], [5, 6, 7, 8]]).unwrap();
        assert_eq!(&b[..6], b"\x93NUMPY");
        let text = String::from_utf8_lossy(&b[..b.len() - 64]).to_string();
        assert!(
            text.contains("'descr': '<i8'") && text.contains("'shape': (2, 4"),
            "{text}"
        );
        assert_eq!(&b[b.len() - 8..], &8i64.to_le_bytes());
        assert_eq!((b.len() - 64) % 16, 0, "header padded to 16 bytes");
    }

    #[test]
    fn npz_is_deterministic_and_a_zip() {
        let a = npz(&[("semantics", npy_u8(&[2, 2, 1], &[0, 1, 2, 3]).unwrap())]).unwrap();
        let b = npz(&[("semantics", npy_u8(&[2, 2, 1], &[0, 1, 2, 3]).unwrap())]).unwrap();
        assert_eq!(a, b);
        assert_eq!(&a[..2], b"PK");
        let mut z = zip::ZipArchive::new(Cursor::new(a)).unwrap();
        let entry = z.by_index(0).unwrap();
        assert_eq!(entry.name(), "semantics.npy");
        // no wall clock in the archive (two calls a second apart would still
        // agree above): the DOS epoch, and a fixed mode
        let t = entry.last_modified();
        assert_eq!(
            (
                t.year(),
                t.month(),
                t.day(),
                t.hour(),
                t.minute(),
                t.second()
            ),
            (1980, 1, 1, 0, 0, 0)
        );
        assert_eq!(entry.unix_mode(), Some(0o100644));
    }

    /// A smooth colour image with noise (as the PAL's), `w` x `h` RGB8, in
    /// integer arithmetic only (no libm, whose last bits may differ between
    /// machines): triangle waves plus xorshift noise.
    fn test_rgb(w: usize, h: usize) -> Vec<u8> {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let triangle = |v: usize| {
            let m = v % 256;
            if m < 128 {
                m
            } else {
                255 - m
            }
        };
        (0..w * h * 3)
            .map(|i| {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                let (x, y, c) = ((i / 3) % w, (i / 3) / w, i % 3);
                (64 + triangle(3 * x * (c + 1) + 2 * y * (3 - c)) + (state % 21) as usize) as u8
            })
            .collect()
    }

    /// SHA-256 of the JPEGs of the test images, one per line: 2448 wide
    /// (the PAL's width), and 101 and 7 wide, which take partial blocks.
    fn jpeg_hashes() -> String {
        use sha2::{Digest, Sha256};
        [(2448, 64), (101, 37), (7, 5)]
            .iter()
            .map(|&(w, h)| {
                let jpg = jpeg_rgb(w as u32, h as u32, &test_rgb(w, h), 92).unwrap();
                format!("{:x}\n", Sha256::digest(&jpg))
            })
            .collect()
    }

    /// The parent's child (run by `jpeg_bytes_do_not_depend_on_simd` with
    /// libjpeg-turbo's SIMD forced off or to SSE2): prints the hashes.
    #[test]
    #[ignore = "run by jpeg_bytes_do_not_depend_on_simd in a child process"]
    fn jpeg_hashes_of_a_child() {
        println!("hashes:\n{}", jpeg_hashes());
    }

    /// libjpeg-turbo picks its SIMD path (AVX2, SSE2 or none) at run time,
    /// from the CPU and the JSIMD_FORCE* variables it reads once: the same
    /// bytes from each, so a dataset does not depend on the machine that
    /// wrote it. The hashes are also pinned (libjpeg-turbo 3.1.0): an
    /// upgrade that changes the bytes fails here.
    #[test]
    fn jpeg_bytes_do_not_depend_on_simd() {
        let here = jpeg_hashes();
        assert_eq!(
            here,
            concat!(
                "50a1126777a10649bc6768918fca1205fa0236d386c2696504ca4c48ff2e7c18\n",
                "0f4d6c515b06c0dc914d342aac50c71b598f1b6359b1ef6cec8316b1ea9b6c55\n",
                "f6f09c0b1ef97818d25efb3f8711f6e54a3c3cf27c059f87d4105b0fe2631b63\n",
            )
        );
        let exe = std::env::current_exe().unwrap();
        let name = format!("{}::jpeg_hashes_of_a_child", module_path!())
            .split_once("::")
            .unwrap()
            .1
            .to_string();
        for force in ["JSIMD_FORCENONE", "JSIMD_FORCESSE2"] {
            let out = std::process::Command::new(&exe)
                .args([
                    "--exact",
                    &name,
                    "--ignored",
                    "--nocapture",
                    "--test-threads=1",
                ])
                .env(force, "1")
                .output()
                .unwrap();
            let text = String::from_utf8_lossy(&out.stdout);
            assert!(out.status.success(), "{force}: {text}");
            let (_, child) = text.split_once("hashes:\n").expect("the child's hashes");
            assert!(child.starts_with(&here), "{force}: {child} against {here}");
        }
    }

    #[test]
    fn jpegs_decode_close_to_their_pixels_and_refuse_a_short_buffer() {
        let (w, h) = (101usize, 37usize);
        let rgb = test_rgb(w, h);
        let jpg = jpeg_rgb(w as u32, h as u32, &rgb, 92).unwrap();
        let back = image::load_from_memory(&jpg).unwrap().into_rgb8();
        assert_eq!(back.dimensions(), (w as u32, h as u32));
        // PSNR of quality 92 on a smooth image with noise: above 30 dB
        let mse = rgb
            .iter()
            .zip(back.as_raw())
            .map(|(&a, &b)| (a as f64 - b as f64).powi(2))
            .sum::<f64>()
            / rgb.len() as f64;
        let psnr = 10.0 * (255.0f64 * 255.0 / mse).log10();
        assert!(psnr > 30.0, "{psnr} dB");
        let err = jpeg_rgb(w as u32, h as u32, &rgb[..rgb.len() - 1], 92).unwrap_err();
        assert!(err.to_string().contains("101 x 37"), "{err}");
    }

    #[test]
    fn png16_round_trips() {
        let v = [0u16, 1, 300, 65535];
        let b = png_gray16(2, 2, &v).unwrap();
        let img = image::load_from_memory(&b).unwrap().into_luma16();
        assert_eq!(img.as_raw().as_slice(), &v);
    }
}

//! Small raster helpers for the report images: bitmap text.

use image::{Rgb, RgbImage};

/// Draws `s` with the 8x8 public-domain bitmap font at integer `scale`.
pub fn draw_text(img: &mut RgbImage, x: u32, y: u32, s: &str, color: Rgb<u8>, scale: u32) {
    use font8x8::UnicodeFonts;
    for (i, ch) in s.chars().enumerate() {
        let Some(glyph) = font8x8::BASIC_FONTS.get(ch) else {
            continue;
        };
        for (gy, bits) in glyph.iter().enumerate() {
            for gx in 0..8 {
                if bits >> gx & 1 == 1 {
                    for sy in 0..scale {
                        for sx in 0..scale {
                            let (px, py) = (
                                x + (i as u32 * 8 + gx) * scale + sx,
                                y + gy as u32 * scale + sy,
                            );
                            if px < img.width() && py < img.height() {
                                img.put_pixel(px, py, color);
                            }
                        }
                    }
                }
            }
        }
    }
}

/// Fills the `w` x `h` rectangle whose top-left corner is (`x`, `y`) with
/// `color`, clipped to the image.
pub fn fill_rect(img: &mut RgbImage, x: u32, y: u32, w: u32, h: u32, color: Rgb<u8>) {
    let (x1, y1) = (
        x.saturating_add(w).min(img.width()),
        y.saturating_add(h).min(img.height()),
    );
    for py in y.min(y1)..y1 {
        for px in x.min(x1)..x1 {
            img.put_pixel(px, py, color);
        }
    }
}

/// Width and height in pixels of `s` drawn by [`draw_text`] at `scale`.
pub fn text_size(s: &str, scale: u32) -> (u32, u32) {
    (s.chars().count() as u32 * 8 * scale, 8 * scale)
}

/// Margin of a label's backing box around its text (pixels).
const LABEL_MARGIN: u32 = 3;

/// Backing colour of labels: dark, so that light text reads on any image
/// (a white sky, a saturated DoLP).
pub const LABEL_BACKING: Rgb<u8> = Rgb([16, 16, 20]);

/// [`draw_text`] on a dark box of [`LABEL_MARGIN`] around the text, whose
/// top-left corner is (`x`, `y`); the text starts inside the margin.
pub fn draw_label(img: &mut RgbImage, x: u32, y: u32, s: &str, color: Rgb<u8>, scale: u32) {
    let (w, h) = text_size(s, scale);
    let m = 2 * LABEL_MARGIN;
    fill_rect(img, x, y, w + m, h + m, LABEL_BACKING);
    draw_text(img, x + LABEL_MARGIN, y + LABEL_MARGIN, s, color, scale);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_label_reads_on_a_white_image() {
        let white = Rgb([255, 255, 255]);
        let text = Rgb([235, 235, 235]);
        let mut img = RgbImage::from_pixel(200, 40, white);
        draw_label(&mut img, 10, 5, "DoLP", text, 2);
        let (w, h) = text_size("DoLP", 2);
        assert_eq!((w, h), (64, 16));
        // the box covers text and margin, and nothing beyond it
        let (x1, y1) = (10 + w + 2 * LABEL_MARGIN, 5 + h + 2 * LABEL_MARGIN);
        for y in 0..img.height() {
            for x in 0..img.width() {
                let inside = (10..x1).contains(&x) && (5..y1).contains(&y);
                let p = *img.get_pixel(x, y);
                if inside {
                    assert!(p == LABEL_BACKING || p == text, "({x}, {y}): {p:?}");
                } else {
                    assert_eq!(p, white, "({x}, {y})");
                }
            }
        }
        // the glyphs are drawn: some text pixels, most of the box dark
        let count = |c: Rgb<u8>| img.pixels().filter(|&&p| p == c).count();
        assert!(count(text) > 50 && count(LABEL_BACKING) > count(text));
    }

    #[test]
    fn a_label_at_the_border_is_clipped() {
        let mut img = RgbImage::new(20, 10);
        draw_label(&mut img, 15, 8, "long text", Rgb([200, 0, 0]), 2);
        assert_eq!(*img.get_pixel(19, 9), LABEL_BACKING);
        assert_eq!(*img.get_pixel(14, 9), Rgb([0, 0, 0]));
    }
}

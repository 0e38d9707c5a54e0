//! A 3 × 5 bitmap font for captions and axis labels in the PNG figures (contact sheets, shadow
//! strips, learning curves): digits, letters (lower case drawn as upper case) and
//! `.,:;-+=/%()_#`; any other character is drawn as `?`.

use image::{Rgb, RgbImage};

/// Rows of a 3 × 5 glyph, three bits each (most significant = left), top row first.
pub fn glyph(c: char) -> [u8; 5] {
    match c.to_ascii_uppercase() {
        '0' => [0b111, 0b101, 0b101, 0b101, 0b111],
        '1' => [0b010, 0b110, 0b010, 0b010, 0b111],
        '2' => [0b110, 0b001, 0b010, 0b100, 0b111],
        '3' => [0b110, 0b001, 0b010, 0b001, 0b110],
        '4' => [0b101, 0b101, 0b111, 0b001, 0b001],
        '5' => [0b111, 0b100, 0b110, 0b001, 0b110],
        '6' => [0b011, 0b100, 0b111, 0b101, 0b111],
        '7' => [0b111, 0b001, 0b010, 0b010, 0b010],
        '8' => [0b111, 0b101, 0b111, 0b101, 0b111],
        '9' => [0b111, 0b101, 0b111, 0b001, 0b110],
        'A' => [0b010, 0b101, 0b111, 0b101, 0b101],
        'B' => [0b110, 0b101, 0b110, 0b101, 0b110],
        'C' => [0b011, 0b100, 0b100, 0b100, 0b011],
        'D' => [0b110, 0b101, 0b101, 0b101, 0b110],
        'E' => [0b111, 0b100, 0b110, 0b100, 0b111],
        'F' => [0b111, 0b100, 0b110, 0b100, 0b100],
        'G' => [0b011, 0b100, 0b101, 0b101, 0b011],
        'H' => [0b101, 0b101, 0b111, 0b101, 0b101],
        'I' => [0b111, 0b010, 0b010, 0b010, 0b111],
        'J' => [0b001, 0b001, 0b001, 0b101, 0b010],
        'K' => [0b101, 0b101, 0b110, 0b101, 0b101],
        'L' => [0b100, 0b100, 0b100, 0b100, 0b111],
        'M' => [0b101, 0b111, 0b111, 0b101, 0b101],
        'N' => [0b110, 0b101, 0b101, 0b101, 0b101],
        'O' => [0b010, 0b101, 0b101, 0b101, 0b010],
        'P' => [0b110, 0b101, 0b110, 0b100, 0b100],
        'Q' => [0b010, 0b101, 0b101, 0b110, 0b011],
        'R' => [0b110, 0b101, 0b110, 0b101, 0b101],
        'S' => [0b011, 0b100, 0b010, 0b001, 0b110],
        'T' => [0b111, 0b010, 0b010, 0b010, 0b010],
        'U' => [0b101, 0b101, 0b101, 0b101, 0b111],
        'V' => [0b101, 0b101, 0b101, 0b101, 0b010],
        'W' => [0b101, 0b101, 0b111, 0b111, 0b101],
        'X' => [0b101, 0b101, 0b010, 0b101, 0b101],
        'Y' => [0b101, 0b101, 0b010, 0b010, 0b010],
        'Z' => [0b111, 0b001, 0b010, 0b100, 0b111],
        ' ' => [0; 5],
        '.' => [0b000, 0b000, 0b000, 0b000, 0b010],
        ',' => [0b000, 0b000, 0b000, 0b010, 0b100],
        ':' => [0b000, 0b010, 0b000, 0b010, 0b000],
        ';' => [0b000, 0b010, 0b000, 0b010, 0b100],
        '-' => [0b000, 0b000, 0b111, 0b000, 0b000],
        '+' => [0b000, 0b010, 0b111, 0b010, 0b000],
        '=' => [0b000, 0b111, 0b000, 0b111, 0b000],
        '/' => [0b001, 0b001, 0b010, 0b100, 0b100],
        '%' => [0b101, 0b001, 0b010, 0b100, 0b101],
        '(' => [0b010, 0b100, 0b100, 0b100, 0b010],
        ')' => [0b010, 0b001, 0b001, 0b001, 0b010],
        '_' => [0b000, 0b000, 0b000, 0b000, 0b111],
        '#' => [0b101, 0b111, 0b101, 0b111, 0b101],
        _ => [0b110, 0b001, 0b010, 0b000, 0b010],
    }
}

/// Writes `text` from `(x, y)` (glyph top left) in `scale`-sized 3 × 5 glyphs with a one-column
/// gap, stopping before a glyph would pass column `x_end`; pixels outside the image are skipped.
pub fn draw_text(
    img: &mut RgbImage,
    (x, y): (u32, u32),
    x_end: u32,
    text: &str,
    scale: u32,
    colour: [u8; 3],
) {
    let advance = 4 * scale;
    for (k, c) in text.chars().enumerate() {
        let gx = x + k as u32 * advance;
        if gx + 3 * scale > x_end {
            break;
        }
        for (row, bits) in glyph(c).into_iter().enumerate() {
            for col in 0..3u32 {
                if bits & (0b100 >> col) == 0 {
                    continue;
                }
                let (bx, by) = (gx + col * scale, y + row as u32 * scale);
                for py in by..(by + scale).min(img.height()) {
                    for px in bx..(bx + scale).min(img.width()) {
                        img.put_pixel(px, py, Rgb(colour));
                    }
                }
            }
        }
    }
}

/// Width in pixels of `text` drawn at `scale`.
pub fn text_width(text: &str, scale: u32) -> u32 {
    (4 * text.chars().count() as u32).saturating_sub(1) * scale
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn glyphs_are_drawn_where_asked_and_clipped_at_the_edges() {
        let mut img = RgbImage::from_pixel(20, 10, Rgb([255, 255, 255]));
        draw_text(&mut img, (1, 1), 20, "1-", 1, [0, 0, 0]);
        let dark = |img: &RgbImage, x, y| img.get_pixel(x, y).0 == [0, 0, 0];
        // '1': the stem's top at column 2, the foot across columns 1–3 on row 5.
        assert!(dark(&img, 2, 1) && dark(&img, 1, 5) && dark(&img, 3, 5) && !dark(&img, 1, 1));
        // '-': the middle row of the second glyph (columns 5–7).
        assert!(dark(&img, 5, 3) && dark(&img, 7, 3) && !dark(&img, 5, 2));
        assert_eq!(glyph('a'), glyph('A'));
        assert_eq!(text_width("ab", 2), 14);
        // Off the right edge: stops (x_end) or clips (image bounds), never panics.
        draw_text(&mut img, (18, 8), 100, "88", 3, [0, 0, 0]);
        assert!(dark(&img, 19, 9));
    }
}

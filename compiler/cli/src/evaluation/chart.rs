//! The comparison drawn for people (`policyc report -o report.svg|report.html`): per target ×
//! scenario cell, the success rate with its 95 % Wilson interval, and the distribution of
//! episode time (box from the quartiles, whiskers to the extremes, every episode a dot).
//!
//! Drawn with plotters' SVG backend in pixel coordinates, as the run plot is, so no font
//! files are needed (the backend writes `<text>` elements). The HTML page embeds that SVG and
//! the table, with no script and nothing fetched from the network.

use super::{render, Cell, Evaluation};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Horizontal room per cell, in pixels.
const CELL_WIDTH: i32 = 120;
const LEFT: i32 = 80;
const RIGHT: i32 = 30;
/// Top and bottom of the success-rate panel and of the time panel.
const RATE_TOP: i32 = 70;
const RATE_BOTTOM: i32 = 300;
const TIME_TOP: i32 = 390;
const TIME_BOTTOM: i32 = 620;
const HEIGHT: u32 = 700;

fn target_colour(target: &str) -> RGBColor {
    match target {
        "bt" => RGBColor(31, 119, 180),
        "fsm" => RGBColor(214, 39, 40),
        "hfsm" => RGBColor(44, 160, 44),
        "seq-fsm" => RGBColor(148, 103, 189),
        _ => RGBColor(127, 127, 127),
    }
}

fn text_style(size: u32, h: HPos, v: VPos) -> TextStyle<'static> {
    TextStyle::from(("sans-serif", size).into_font()).pos(Pos::new(h, v))
}

fn draw_error<E: std::error::Error + Send + Sync>(error: DrawingAreaErrorKind<E>) -> String {
    format!("cannot draw the chart: {error}")
}

/// A round axis maximum at or above `value` (1, 2, 5 × 10^k).
fn nice_ceiling(value: f64) -> f64 {
    if value <= 0.0 {
        return 1.0;
    }
    let magnitude = 10f64.powf(value.log10().floor());
    [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * magnitude).find(|&m| m >= value).unwrap_or(10.0 * magnitude)
}

/// The `q`-quantile of sorted `times` by linear interpolation (for the box).
fn quantile(times: &[f64], q: f64) -> f64 {
    if times.is_empty() {
        return 0.0;
    }
    let position = q * (times.len() - 1) as f64;
    let (low, high) = (position.floor() as usize, position.ceil() as usize);
    times[low] + (times[high] - times[low]) * (position - low as f64)
}

/// The chart as an SVG document titled `title`.
pub fn svg(evaluation: &Evaluation, title: &str) -> Result<String, String> {
    let cells = &evaluation.cells;
    let width = (LEFT + RIGHT + CELL_WIDTH * cells.len().max(1) as i32).max(640) as u32;
    let centre = |index: usize| LEFT + CELL_WIDTH * index as i32 + CELL_WIDTH / 2;
    let plot_right = width as i32 - RIGHT;
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (width, HEIGHT)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_error)?;
        root.draw(&Text::new(title.to_string(), (LEFT, 14), ("sans-serif", 18).into_font()))
            .map_err(draw_error)?;

        // Success rate: gridlines at quarters, one interval bar and point per cell.
        let rate_y = |rate: f64| RATE_BOTTOM - ((RATE_BOTTOM - RATE_TOP) as f64 * rate).round() as i32;
        root.draw(&Text::new(
            "success rate with 95% Wilson interval".to_string(),
            (LEFT, RATE_TOP - 26),
            ("sans-serif", 14).into_font(),
        ))
        .map_err(draw_error)?;
        for quarter in 0..=4 {
            let rate = quarter as f64 / 4.0;
            let y = rate_y(rate);
            root.draw(&PathElement::new(
                vec![(LEFT, y), (plot_right, y)],
                RGBColor(225, 225, 225).stroke_width(1),
            ))
            .map_err(draw_error)?;
            root.draw(&Text::new(
                format!("{:.0}%", rate * 100.0),
                (LEFT - 8, y),
                text_style(12, HPos::Right, VPos::Center),
            ))
            .map_err(draw_error)?;
        }
        for (index, cell) in cells.iter().enumerate() {
            let x = centre(index);
            let colour = target_colour(&cell.target);
            let (low, high) = (rate_y(cell.interval.0), rate_y(cell.interval.1));
            let bar = colour.stroke_width(2);
            root.draw(&PathElement::new(vec![(x, low), (x, high)], bar)).map_err(draw_error)?;
            for y in [low, high] {
                root.draw(&PathElement::new(vec![(x - 8, y), (x + 8, y)], bar)).map_err(draw_error)?;
            }
            root.draw(&Circle::new((x, rate_y(cell.rate)), 5, colour.filled())).map_err(draw_error)?;
            root.draw(&Text::new(
                format!("{}/{}", cell.successes, cell.episodes),
                (x + 12, rate_y(cell.rate)),
                text_style(11, HPos::Left, VPos::Center),
            ))
            .map_err(draw_error)?;
            draw_cell_label(&root, cell, x, RATE_BOTTOM + 8)?;
        }

        // Episode time: box from the quartiles, whiskers to min and max, dots for episodes.
        let max_time = nice_ceiling(cells.iter().flat_map(|c| c.times.last().copied()).fold(0.0, f64::max));
        let time_y = |t: f64| TIME_BOTTOM - ((TIME_BOTTOM - TIME_TOP) as f64 * t / max_time).round() as i32;
        root.draw(&Text::new(
            "episode time (simulated seconds): quartiles, extremes, every episode".to_string(),
            (LEFT, TIME_TOP - 26),
            ("sans-serif", 14).into_font(),
        ))
        .map_err(draw_error)?;
        for step in 0..=4 {
            let t = max_time * step as f64 / 4.0;
            let y = time_y(t);
            root.draw(&PathElement::new(
                vec![(LEFT, y), (plot_right, y)],
                RGBColor(225, 225, 225).stroke_width(1),
            ))
            .map_err(draw_error)?;
            root.draw(&Text::new(
                format!("{t:.0} s"),
                (LEFT - 8, y),
                text_style(12, HPos::Right, VPos::Center),
            ))
            .map_err(draw_error)?;
        }
        for (index, cell) in cells.iter().enumerate() {
            let Some((&first, &last)) = cell.times.first().zip(cell.times.last()) else { continue };
            let x = centre(index);
            let colour = target_colour(&cell.target);
            let line = colour.stroke_width(1);
            let (q1, median, q3) =
                (quantile(&cell.times, 0.25), quantile(&cell.times, 0.5), quantile(&cell.times, 0.75));
            root.draw(&PathElement::new(vec![(x, time_y(first)), (x, time_y(q1))], line))
                .map_err(draw_error)?;
            root.draw(&PathElement::new(vec![(x, time_y(q3)), (x, time_y(last))], line))
                .map_err(draw_error)?;
            for t in [first, last] {
                root.draw(&PathElement::new(vec![(x - 6, time_y(t)), (x + 6, time_y(t))], line))
                    .map_err(draw_error)?;
            }
            root.draw(&Rectangle::new(
                [(x - 18, time_y(q3)), (x + 18, time_y(q1))],
                colour.mix(0.2).filled(),
            ))
            .map_err(draw_error)?;
            root.draw(&Rectangle::new([(x - 18, time_y(q3)), (x + 18, time_y(q1))], line))
                .map_err(draw_error)?;
            root.draw(&PathElement::new(
                vec![(x - 18, time_y(median)), (x + 18, time_y(median))],
                colour.stroke_width(3),
            ))
            .map_err(draw_error)?;
            // Dots beside the box, spread over a few columns so equal times stay visible.
            for (episode, &t) in cell.times.iter().enumerate() {
                let dx = 26 + 4 * (episode % 5) as i32;
                root.draw(&Circle::new((x + dx, time_y(t)), 2, colour.mix(0.6).filled()))
                    .map_err(draw_error)?;
            }
            draw_cell_label(&root, cell, x, TIME_BOTTOM + 8)?;
        }
        root.present().map_err(draw_error)?;
    }
    Ok(out)
}

fn draw_cell_label(
    root: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
    cell: &Cell,
    x: i32,
    y: i32,
) -> Result<(), String> {
    root.draw(&Text::new(cell.target.clone(), (x, y), text_style(13, HPos::Center, VPos::Top)))
        .map_err(draw_error)?;
    root.draw(&Text::new(cell.scenario.clone(), (x, y + 16), text_style(11, HPos::Center, VPos::Top)))
        .map_err(draw_error)?;
    Ok(())
}

/// Escape text for HTML.
fn escape(text: &str) -> String {
    text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// A self-contained page: the chart inline and the table, no script, nothing fetched.
pub fn html(evaluation: &Evaluation, title: &str) -> Result<String, String> {
    let chart = svg(evaluation, title)?;
    let table = render::table(evaluation);
    Ok(format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{title}</title>\n\
         <style>body {{ font-family: sans-serif; margin: 2em; }} pre {{ font-size: 13px; }}</style>\n\
         </head>\n<body>\n<h1>{title}</h1>\n{chart}\n<pre>{table}</pre>\n</body>\n</html>\n",
        title = escape(title),
        table = escape(&table),
    ))
}

//! The page: HTML, CSS and JS embedded in the binary (no build step, no external URL).

const HTML: &str = include_str!("page/index.html");
const CSS: &str = include_str!("page/station.css");
const JS: &str = include_str!("page/station.js");

/// The page with its style and script inlined (one request, nothing else to authorise), sending
/// commands at `command_rate_hz`.
pub fn html(command_rate_hz: f64) -> String {
    HTML.replace("{{COMMAND_RATE_HZ}}", &command_rate_hz.to_string())
        .replace("/*STATION_CSS*/", CSS)
        .replace("/*STATION_JS*/", JS)
}

//! Pen input (filled by the input issue).

//! geosketch-shaders

//! geosketch-platform

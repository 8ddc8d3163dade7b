//! Pen or finger: what each platform lets us tell, and the user's override.
//!
//! winit 0.30 reports a pen on Windows, iOS and Android as a touch, and on macOS, Wayland
//! and the web as a mouse; it never says which tool it is. The tells that exist: on iOS only
//! the Apple Pencil reports an altitude angle; on Windows a pen hovers (moves without
//! touching) before it comes down; on X11 a tablet sends raw axis motion (pressure).

/// The platform the samples come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Platform {
    /// Windows.
    Windows,
    /// macOS.
    MacOs,
    /// Linux on X11.
    X11,
    /// Linux on Wayland.
    Wayland,
    /// iOS and iPadOS.
    Ios,
    /// Android.
    Android,
    /// A web browser.
    Web,
}

/// What the windowing layer delivered for a pointer.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RawPointer {
    /// It came as a touch (else as a mouse).
    pub touch: bool,
    /// A pressure value came with it.
    pub force: bool,
    /// An altitude angle came with it (iOS: only the Apple Pencil).
    pub altitude: bool,
    /// It moved without touching before it came down (Windows: a hovering pen).
    pub hovered_before_down: bool,
    /// The device sent raw axis motion (X11: a tablet tool).
    pub axis_motion: bool,
    /// The device says it is an eraser.
    pub eraser: bool,
}

/// The user's choice, for devices whose pen cannot be told from a finger.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum KindOverride {
    /// Decide from what the platform delivers.
    #[default]
    Auto,
    /// Every touch is a pen (a tablet whose pen arrives as touch, with no tell).
    TouchIsPen,
    /// Every touch is a finger.
    TouchIsFinger,
}

/// The kind of a pointer.
pub fn classify(raw: &RawPointer, platform: Platform, choice: KindOverride) -> crate::PointerKind {
    use crate::PointerKind as K;
    if raw.eraser {
        return K::Eraser;
    }
    if !raw.touch {
        // A mouse, unless an X11 tablet gives itself away by its axes.
        return if platform == Platform::X11 && raw.axis_motion {
            K::Pen
        } else {
            K::Mouse
        };
    }
    match choice {
        KindOverride::TouchIsPen => return K::Pen,
        KindOverride::TouchIsFinger => return K::Touch,
        KindOverride::Auto => {}
    }
    let pen = match platform {
        Platform::Ios => raw.altitude,
        Platform::Windows => raw.hovered_before_down,
        // Android reports pressure for fingers too, and the web a constant: no tell.
        _ => false,
    };
    if pen { K::Pen } else { K::Touch }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::PointerKind;

    #[test]
    fn platform_tells() {
        let pencil = RawPointer {
            touch: true,
            force: true,
            altitude: true,
            ..Default::default()
        };
        let finger = RawPointer {
            touch: true,
            ..Default::default()
        };
        assert_eq!(
            classify(&pencil, Platform::Ios, KindOverride::Auto),
            PointerKind::Pen
        );
        assert_eq!(
            classify(&finger, Platform::Ios, KindOverride::Auto),
            PointerKind::Touch
        );
        let hovering = RawPointer {
            touch: true,
            hovered_before_down: true,
            ..Default::default()
        };
        assert_eq!(
            classify(&hovering, Platform::Windows, KindOverride::Auto),
            PointerKind::Pen
        );
        let tablet = RawPointer {
            axis_motion: true,
            ..Default::default()
        };
        assert_eq!(
            classify(&tablet, Platform::X11, KindOverride::Auto),
            PointerKind::Pen
        );
        assert_eq!(
            classify(&tablet, Platform::Wayland, KindOverride::Auto),
            PointerKind::Mouse
        );
        let android = RawPointer {
            touch: true,
            force: true,
            ..Default::default()
        };
        assert_eq!(
            classify(&android, Platform::Android, KindOverride::Auto),
            PointerKind::Touch
        );
        assert_eq!(
            classify(&android, Platform::Android, KindOverride::TouchIsPen),
            PointerKind::Pen
        );
        assert_eq!(
            classify(&pencil, Platform::Ios, KindOverride::TouchIsFinger),
            PointerKind::Touch
        );
        let eraser = RawPointer {
            eraser: true,
            ..Default::default()
        };
        assert_eq!(
            classify(&eraser, Platform::Windows, KindOverride::Auto),
            PointerKind::Eraser
        );
    }
}

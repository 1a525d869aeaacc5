//! Software preview renderer.

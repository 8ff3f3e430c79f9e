//! The browser console (see README).

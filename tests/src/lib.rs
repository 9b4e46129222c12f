//! Independent reference implementations used by the cross-check tests.

//! CSV tables written a whole row at a time.

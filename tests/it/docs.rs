//! placeholder: docs coverage test (being written)

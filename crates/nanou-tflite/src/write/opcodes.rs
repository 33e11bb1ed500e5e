//! The model's operator-code table, filled as operators are encoded.

use std::collections::HashMap;

use crate::opcode::{builtin_code, int8_version};
use crate::schema;

/// TFLite's `BuiltinOperator_PLACEHOLDER_FOR_GREATER_OP_CODES`: what `deprecated_builtin_code`
/// holds for codes that do not fit its signed byte.
const PLACEHOLDER_FOR_GREATER_OP_CODES: i32 = 127;

/// The operator-code table, one entry per distinct (builtin, version).
#[derive(Default)]
pub(super) struct OpCodes {
    pub(super) table: Vec<schema::OperatorCode>,
    index: HashMap<(i32, i32), u32>,
}

impl OpCodes {
    /// Index of the code of `op`, adding it on first use.
    pub(super) fn index_of(&mut self, op: &crate::Operator) -> u32 {
        let code = builtin_code(&op.kind);
        let version = int8_version(op);
        *self.index.entry((code, version)).or_insert_with(|| {
            let builtin = schema::BuiltinOperator::try_from(code)
                .expect("every OpKind code is in the committed schema");
            self.table.push(schema::OperatorCode {
                // Both fields are set so that runtimes from before and after the extended
                // `builtin_code` field read the same op.
                deprecated_builtin_code: code.min(PLACEHOLDER_FOR_GREATER_OP_CODES) as i8,
                custom_code: None,
                version,
                builtin_code: builtin,
            });
            (self.table.len() - 1) as u32
        })
    }
}

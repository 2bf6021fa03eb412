//! A graph under construction: named constants and operator nodes, each value named once.
//!
//! Every family's step is written with the same few operators on row-major `[N, width]`
//! tensors, a row per state being stepped, so the builder offers exactly those: affine maps
//! (`MatMul` by a transposed weight matrix, `Add` of a bias), elementwise operators, column
//! slices and concatenation along the feature axis.

use super::proto::{attribute_type, data_type, AttributeProto, NodeProto, TensorProto};
use std::collections::HashMap;

/// Nodes in topological order (each is added after its inputs) and the constants they read.
#[derive(Debug, Default)]
pub(crate) struct Graph {
    pub nodes: Vec<NodeProto>,
    pub initializers: Vec<TensorProto>,
    /// Slice bounds already written, so each pair of indices is one constant.
    indices: HashMap<i64, String>,
    /// Values named so far, for fresh names.
    count: usize,
}

impl Graph {
    /// A name not used before, `stem` and a number.
    fn fresh(&mut self, stem: &str) -> String {
        self.count += 1;
        format!("{stem}_{}", self.count)
    }

    /// A DOUBLE constant of shape `dims` holding `values` (row-major).
    pub fn constant(&mut self, stem: &str, dims: &[usize], values: &[f64]) -> String {
        debug_assert_eq!(dims.iter().product::<usize>(), values.len());
        let name = self.fresh(stem);
        let raw_data = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.initializers.push(TensorProto {
            dims: dims.iter().map(|&d| d as i64).collect(),
            data_type: data_type::DOUBLE,
            name: name.clone(),
            raw_data,
        });
        name
    }

    /// A DOUBLE scalar constant.
    pub fn scalar(&mut self, stem: &str, value: f64) -> String {
        self.constant(stem, &[], &[value])
    }

    /// The constant `Aᵀ` of a row-major `rows x cols` matrix `A`, shape `[cols, rows]`: a row
    /// vector times it is `A` applied to the row.
    pub fn transposed(&mut self, stem: &str, a: &[f64], rows: usize, cols: usize) -> String {
        let t = transpose(a, rows, cols);
        self.constant(stem, &[cols, rows], &t)
    }

    /// `[A_1; …; A_k]ᵀ`, shape `[cols, k · rows]`, of row-major `rows x cols` blocks of `theta`
    /// starting at `starts`: one product of a row by it gives every block's output side by side
    /// (every gate of a gated network at once).
    pub fn stacked_transposed(
        &mut self,
        stem: &str,
        theta: &[f64],
        starts: &[usize],
        rows: usize,
        cols: usize,
    ) -> String {
        let width = starts.len() * rows;
        let mut t = vec![0.0; cols * width];
        for (k, &start) in starts.iter().enumerate() {
            let block = transpose(&theta[start..start + rows * cols], rows, cols);
            for j in 0..cols {
                t[j * width + k * rows..j * width + (k + 1) * rows]
                    .copy_from_slice(&block[j * rows..(j + 1) * rows]);
            }
        }
        self.constant(stem, &[cols, width], &t)
    }

    /// The concatenation of `len`-long pieces of `theta` starting at `starts`, shape `[k · len]`.
    pub fn stacked(&mut self, stem: &str, theta: &[f64], starts: &[usize], len: usize) -> String {
        let values: Vec<f64> = starts.iter().flat_map(|&s| theta[s..s + len].iter().copied()).collect();
        self.constant(stem, &[values.len()], &values)
    }

    /// `x Aᵀ + b` for a row-major `rows x cols` matrix `A` at `a` in `theta` and `b` at `b`.
    pub fn affine(
        &mut self,
        stem: &str,
        x: &str,
        theta: &[f64],
        (a, b): (usize, usize),
        rows: usize,
        cols: usize,
    ) -> String {
        let w = self.transposed(&format!("{stem}_weight"), &theta[a..a + rows * cols], rows, cols);
        let bias = self.constant(&format!("{stem}_bias"), &[rows], &theta[b..b + rows]);
        let product = self.matmul(x, &w);
        self.add(&product, &bias)
    }

    /// A one-element INT64 constant, shared by every node that needs the same value.
    fn index(&mut self, value: i64) -> String {
        if let Some(name) = self.indices.get(&value) {
            return name.clone();
        }
        let name = self.fresh("index");
        self.initializers.push(TensorProto {
            dims: vec![1],
            data_type: data_type::INT64,
            name: name.clone(),
            raw_data: value.to_le_bytes().to_vec(),
        });
        self.indices.insert(value, name.clone());
        name
    }

    /// A node of the default ONNX domain with one output, named from `op`.
    pub fn op(&mut self, op: &str, inputs: &[&str]) -> String {
        self.op_with(op, inputs, Vec::new())
    }

    fn op_with(&mut self, op: &str, inputs: &[&str], attribute: Vec<AttributeProto>) -> String {
        let output = self.fresh(&op.to_lowercase());
        self.nodes.push(NodeProto {
            input: inputs.iter().map(|s| s.to_string()).collect(),
            output: vec![output.clone()],
            name: output.clone(),
            op_type: op.to_string(),
            attribute,
            domain: String::new(),
        });
        output
    }

    /// `a + b` (broadcasting).
    pub fn add(&mut self, a: &str, b: &str) -> String {
        self.op("Add", &[a, b])
    }
    /// `a − b` (broadcasting).
    pub fn sub(&mut self, a: &str, b: &str) -> String {
        self.op("Sub", &[a, b])
    }
    /// `a ∘ b` (broadcasting).
    pub fn mul(&mut self, a: &str, b: &str) -> String {
        self.op("Mul", &[a, b])
    }
    /// `a / b` (broadcasting).
    pub fn div(&mut self, a: &str, b: &str) -> String {
        self.op("Div", &[a, b])
    }
    /// Logistic sigmoid.
    pub fn sigmoid(&mut self, a: &str) -> String {
        self.op("Sigmoid", &[a])
    }
    /// Hyperbolic tangent.
    pub fn tanh(&mut self, a: &str) -> String {
        self.op("Tanh", &[a])
    }
    /// `a b` (matrix product).
    pub fn matmul(&mut self, a: &str, b: &str) -> String {
        self.op("MatMul", &[a, b])
    }

    /// Columns `start..end` of `[N, width]` values.
    pub fn columns(&mut self, x: &str, start: usize, end: usize) -> String {
        let (s, e, axis) = (self.index(start as i64), self.index(end as i64), self.index(1));
        self.op("Slice", &[x, &s, &e, &axis])
    }

    /// The parts side by side along the feature axis.
    pub fn concat(&mut self, parts: &[&str]) -> String {
        let axis =
            AttributeProto { name: "axis".into(), i: 1, ints: Vec::new(), r#type: attribute_type::INT };
        self.op_with("Concat", parts, vec![axis])
    }

    /// Renames the value `old` to `new` wherever a node writes or reads it (a graph output
    /// takes the name of the node that computes it).
    pub fn rename(&mut self, old: &str, new: &str) {
        for node in &mut self.nodes {
            for name in node.input.iter_mut().chain(node.output.iter_mut()) {
                if name == old {
                    *name = new.to_string();
                }
            }
            if node.name == old {
                node.name = new.to_string();
            }
        }
    }
}

/// The transpose of a row-major `rows x cols` matrix, row-major `cols x rows`.
pub(crate) fn transpose(a: &[f64], rows: usize, cols: usize) -> Vec<f64> {
    let mut t = vec![0.0; rows * cols];
    for i in 0..rows {
        for j in 0..cols {
            t[j * rows + i] = a[i * cols + j];
        }
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_transpose_swaps_rows_and_columns() {
        assert_eq!(transpose(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0], 2, 3), vec![1.0, 4.0, 2.0, 5.0, 3.0, 6.0]);
    }

    #[test]
    fn names_are_unique_and_slice_bounds_are_shared() {
        let mut g = Graph::default();
        let a = g.columns("x", 0, 3);
        let b = g.columns("x", 3, 6);
        assert_ne!(a, b);
        // 0, 3, 6 and the axis 1: four index constants for two slices.
        assert_eq!(g.initializers.len(), 4);
        g.rename(&b, "y");
        assert_eq!(g.nodes[1].output, vec!["y".to_string()]);
    }
}

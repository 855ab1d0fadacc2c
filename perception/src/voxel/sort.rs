//! The grid's stable LSD radix sort, with a kept double buffer.

/// Digits of at most this many bits per pass of [`radix_sort`].
pub(super) const DIGIT_BITS: u32 = 11;

/// Stable LSD radix sort of `items` by `key`: as few passes as the keys' significant bits
/// need, with digits of up to [`DIGIT_BITS`] (the histograms counted in one pass first),
/// skipping the digits all keys share; `buffer` is the other half of the double buffer.
pub(crate) fn radix_sort<T: Copy + Default>(
    items: &mut Vec<T>,
    buffer: &mut Vec<T>,
    key: impl Fn(&T) -> u64,
) {
    let bits = 64 - items.iter().fold(0, |acc, it| acc | key(it)).leading_zeros();
    let passes = bits.div_ceil(DIGIT_BITS) as usize;
    if passes == 0 {
        return;
    }
    let width = bits.div_ceil(passes as u32);
    let digit = |key: u64, pass: usize| (key >> (width as usize * pass)) as usize & ((1 << width) - 1);
    let mut counts = [[0u32; 1 << DIGIT_BITS]; 64usize.div_ceil(DIGIT_BITS as usize)];
    for it in items.iter() {
        let k = key(it);
        for (pass, c) in counts[..passes].iter_mut().enumerate() {
            c[digit(k, pass)] += 1;
        }
    }
    buffer.clear();
    buffer.resize(items.len(), T::default());
    for (pass, count) in counts[..passes].iter().enumerate() {
        if count.iter().any(|&c| c as usize == items.len()) {
            continue;
        }
        let mut offsets = [0u32; 1 << DIGIT_BITS];
        let mut sum = 0;
        for (o, &c) in offsets.iter_mut().zip(count) {
            (*o, sum) = (sum, sum + c);
        }
        for it in items.iter() {
            let d = digit(key(it), pass);
            buffer[offsets[d] as usize] = *it;
            offsets[d] += 1;
        }
        std::mem::swap(items, buffer);
    }
}

<root BTCPP_format="4">
  <BehaviorTree>
    <ReactiveFallback>
      <AlwaysFailure/>
      <TestA/>
    </ReactiveFallback>
  </BehaviorTree>
</root>

  <root BTCPP_format="4">
    <BehaviorTree ID="Parent">
      <SubTree ID="Child" name="child" />
    </BehaviorTree>
  </root>
  
